"""IRIS benchmark against Drake's `pydrake.geometry.optimization.Iris` (issue #5)."""
