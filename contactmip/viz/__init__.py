"""Figures (matplotlib, Agg backend), one function per figure type, saved to files."""
