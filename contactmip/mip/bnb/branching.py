"""Branching variable choice: pseudo-costs, with strong branching on unreliable candidates
(reliability branching). Gains are per unit of fractionality, measured on certified bounds."""
from __future__ import annotations

import numpy as np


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
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = self.sum / self.cnt
        for d in range(2):
            seen = self.cnt[d] > 0
            fill = mean[d, seen].mean() if seen.any() else 1.0
            top = mean[d, seen].max() if seen.any() else 1.0
            mean[d, ~seen] = fill
            hit = self.infeasible[d] > 0
            mean[d, hit] = (np.where(seen, self.sum[d], 0.0)[hit] + self.infeasible[d, hit] * top) / \
                (self.cnt[d, hit] + self.infeasible[d, hit])
        return mean

    def scores(self, cand: np.ndarray, frac: np.ndarray) -> np.ndarray:
        """Product score of the candidates at fractional parts ``frac`` (x - floor x)."""
        est = self.estimates()
        down = est[0, cand] * frac
        up = est[1, cand] * (1.0 - frac)
        return np.maximum(down, 1e-6) * np.maximum(up, 1e-6)

    def unreliable(self, cand: np.ndarray) -> np.ndarray:
        return (self.cnt[:, cand] + self.infeasible[:, cand]).min(axis=0) < self.reliability
