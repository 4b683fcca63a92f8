"""LVIS: learning from value-function intervals (thesis ch. 5)."""
