"""Benchmark of the bnb back-end against SCIP and Gurobi: ``python -m bench.bnb [--quick]``."""
