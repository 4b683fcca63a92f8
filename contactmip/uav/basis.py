"""Polynomial bases on t in [0, 1] (thesis eq. 3.3): shifted Legendre (the original's default)
and monomial, with conversion to power coefficients, derivatives and time scaling.

A piece is P(t) = sum_k C_k Phi_k(t) with C of shape (d + 1, n). ``Basis.T`` holds the power
coefficients of each basis function: Phi_k(t) = sum_i T[k, i] t^i, so the power coefficients of
P are ``T.T @ C``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import factorial

import numpy as np
from numpy.polynomial import Legendre, Polynomial

from .errors import UAVError

BASES = ("legendre", "monomial")


@dataclass(frozen=True)
class Basis:
    """Degree-``degree`` basis of kind "legendre" (shifted to [0, 1]) or "monomial"."""

    kind: str = "legendre"
    degree: int = 3

    def __post_init__(self):
        if self.kind not in BASES:
            raise UAVError(f"unknown basis {self.kind!r}; use one of {BASES}")
        if not (isinstance(self.degree, (int, np.integer)) and self.degree >= 1):
            raise UAVError(f"polynomial degree must be an integer >= 1, got {self.degree!r}")

    @property
    def size(self) -> int:
        return self.degree + 1

    @property
    def T(self) -> np.ndarray:
        """(d+1, d+1): row k = power coefficients of Phi_k."""
        return power_table(self.kind, self.degree)

    @property
    def abs_integrals(self) -> np.ndarray:
        """int_0^1 |Phi_k(t)| dt per basis function (see ``abs_integrals``)."""
        return abs_integrals(self.kind, self.degree)

    def to_power(self, C: np.ndarray) -> np.ndarray:
        """Power coefficients (..., d+1, n) of basis coefficients C (..., d+1, n)."""
        return np.einsum("ki,...kn->...in", self.T, C)

    def from_power(self, p: np.ndarray) -> np.ndarray:
        """Basis coefficients of power coefficients p (..., d+1, n)."""
        return np.einsum("ik,...in->...kn", np.linalg.inv(self.T), p)


@lru_cache(maxsize=None)
def power_table(kind: str, degree: int) -> np.ndarray:
    """(d+1, d+1), read-only: row k = power coefficients of basis function k (computed once per
    kind and degree; every plan builds Bases anew)."""
    if kind == "monomial":
        T = np.eye(degree + 1)
    else:
        T = np.zeros((degree + 1, degree + 1))
        for k in range(degree + 1):
            c = Legendre.basis(k, domain=[0.0, 1.0]).convert(kind=Polynomial).coef
            T[k, :c.size] = c
    T.setflags(write=False)
    return T


@lru_cache(maxsize=None)
def abs_integrals(kind: str, degree: int) -> np.ndarray:
    """int_0^1 |Phi_k(t)| dt per basis function, exactly: the antiderivative's increments between
    consecutive roots of Phi_k in [0, 1] (read-only, computed once per kind and degree)."""
    T = power_table(kind, degree)
    out = np.empty(degree + 1)
    for k, c in enumerate(T):
        r = np.polynomial.polynomial.polyroots(c) if np.any(c[1:]) else np.zeros(0)
        r = np.sort(r.real[(np.abs(r.imag) < 1e-12) & (r.real > 0) & (r.real < 1)])
        F = np.polynomial.polynomial.polyint(c)
        out[k] = np.abs(np.diff(np.polynomial.polynomial.polyval(np.r_[0.0, r, 1.0], F))).sum()
    out.setflags(write=False)
    return out


def derivative_row(degree: int, t: float, order: int) -> np.ndarray:
    """Row e with e @ p = d^order/dt^order of sum_i p_i t^i at t."""
    i = np.arange(degree + 1)
    coef = np.array([factorial(k) / factorial(k - order) if k >= order else 0.0 for k in i])
    powers = np.where(i >= order, i - order, 0)
    return coef * np.power(float(t), powers)


def derivative_gram(degree: int, order: int) -> np.ndarray:
    """G with p' G p = int_0^1 (d^order/dt^order sum_i p_i t^i)^2 dt (eqs. 3.18, 3.19)."""
    i = np.arange(degree + 1)
    c = np.array([factorial(k) / factorial(k - order) if k >= order else 0.0 for k in i])
    e = np.maximum(i - order, 0)
    G = np.outer(c, c) / (e[:, None] + e[None, :] + 1.0)
    return G


def power_derivative(p: np.ndarray, order: int = 1) -> np.ndarray:
    """Power coefficients (..., d+1, n) of the order-th derivative (same length, zero-padded)."""
    d = p.shape[-2] - 1
    out = np.asarray(p, dtype=float)
    for _ in range(order):
        i = np.arange(1, d + 1, dtype=float)
        nxt = np.zeros_like(out)
        nxt[..., :-1, :] = out[..., 1:, :] * i[:, None]
        out = nxt
    return out


def power_eval(p: np.ndarray, t) -> np.ndarray:
    """Values (len(t), n) of one piece with power coefficients p (d+1, n) at times t."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    V = np.vander(t, p.shape[0], increasing=True)
    return V @ p
