"""Model files: free MPS (:mod:`.mps`) and CPLEX LP (:mod:`.lp`), optionally gzipped, with
what both share in :mod:`.common`. ``read_model`` / ``write_model`` choose by the suffix.
"""
from __future__ import annotations

from ..standard import StandardForm
from .common import INF_VALUE, model_format
from .lp import read_lp, write_lp
from .mps import read_mps, write_mps

__all__ = ["INF_VALUE", "read_lp", "read_model", "read_mps", "write_lp", "write_model",
           "write_mps"]


def write_model(std: StandardForm, path) -> None:
    """Write ``std`` as MPS or LP, chosen by the suffix (``.mps``, ``.lp``, optionally ``.gz``)."""
    (write_mps if model_format(path) == "mps" else write_lp)(std, path)


def read_model(path) -> StandardForm:
    """Read an MPS or LP file, chosen by the suffix (``.mps``, ``.lp``, optionally ``.gz``)."""
    return (read_mps if model_format(path) == "mps" else read_lp)(path)
