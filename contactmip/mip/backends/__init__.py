"""Solver back-ends; each module has ``available()`` and ``solve(std, ...)`` with one signature."""
