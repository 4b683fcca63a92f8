"""Branching variable choice: pseudo-costs, with strong branching on unreliable candidates
(reliability branching). Gains are per unit of fractionality, measured on certified bounds."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _estimates(total, cnt, infeasible):
    """PseudoCosts.estimates as one loop (it runs at every branching; numpy's dozen small
    calls cost ~40 us there)."""
    mean = np.empty_like(total)
    for d in range(2):
        seen, acc, top = 0, 0.0, -np.inf
        for k in range(total.shape[1]):
            if cnt[d, k] > 0:
                g = total[d, k] / cnt[d, k]
                seen += 1
                acc += g
                top = max(top, g)
        fill = acc / seen if seen else 1.0
        top = top if seen else 1.0
        for k in range(total.shape[1]):
            if infeasible[d, k] > 0:
                mean[d, k] = (total[d, k] + infeasible[d, k] * top) / (cnt[d, k] + infeasible[d, k])
            elif cnt[d, k] > 0:
                mean[d, k] = total[d, k] / cnt[d, k]
            else:
                mean[d, k] = fill
    return mean


@numba.njit(cache=True, nogil=True)
def _scores(est, cand, frac):
    """max(down gain, 1e-6) * max(up gain, 1e-6) per candidate (PseudoCosts.scores)."""
    out = np.empty(cand.size)
    for i in range(cand.size):
        k = cand[i]
        out[i] = max(est[0, k] * frac[i], 1e-6) * max(est[1, k] * (1.0 - frac[i]), 1e-6)
    return out


class PseudoCosts:
    """Per integer column: summed bound gains and counts, down and up, and how often that side
    was found infeasible (strong branching; no gain to average, but a measurement)."""

    def __init__(self, n_int: int, reliability: int = 2):
        self.sum = np.zeros((2, n_int))
        self.cnt = np.zeros((2, n_int))
        self.infeasible = np.zeros((2, n_int))
        self.reliability = reliability

    def update(self, k: int, up: bool, gain: float, frac: float) -> None:
        if np.isfinite(gain) and frac > 1e-9:
            self.sum[int(up), k] += max(gain, 0.0) / frac
            self.cnt[int(up), k] += 1

    def update_infeasible(self, k: int, up: bool) -> None:
        self.infeasible[int(up), k] += 1

    def estimates(self) -> np.ndarray:
        """Mean gain per unit, an infeasible side counted as the largest mean gain of its
        direction; columns never measured take the mean of the measured ones."""
        return _estimates(self.sum, self.cnt, self.infeasible)

    def scores(self, cand: np.ndarray, frac: np.ndarray) -> np.ndarray:
        """Product score of the candidates at fractional parts ``frac`` (x - floor x)."""
        return _scores(self.estimates(), cand, frac)

    def unreliable(self, cand: np.ndarray) -> np.ndarray:
        return (self.cnt[:, cand] + self.infeasible[:, cand]).min(axis=0) < self.reliability
