"""Pseudo-cost estimates against their documented rule, written out element by element."""
import numpy as np

from contactmip.mip.bnb.branching import PseudoCosts


def rule(total, cnt, infeasible):
    """Mean gain per unit; an infeasible side counts as the largest mean gain of its direction;
    a column never measured takes the mean of the measured ones (1 when none is)."""
    out = np.empty_like(total)
    for d in range(2):
        means = [total[d, k] / cnt[d, k] for k in range(total.shape[1]) if cnt[d, k] > 0]
        fill = float(np.mean(means)) if means else 1.0
        top = max(means) if means else 1.0
        for k in range(total.shape[1]):
            if infeasible[d, k]:
                out[d, k] = (total[d, k] + infeasible[d, k] * top) / (cnt[d, k] + infeasible[d, k])
            else:
                out[d, k] = total[d, k] / cnt[d, k] if cnt[d, k] else fill
    return out


def test_estimates_follow_the_rule():
    rng = np.random.default_rng(0)
    for _ in range(200):
        pc = PseudoCosts(8)
        for _ in range(rng.integers(0, 25)):
            k, up = int(rng.integers(8)), bool(rng.integers(2))
            if rng.uniform() < 0.2:
                pc.update_infeasible(k, up)
            else:
                pc.update(k, up, rng.exponential(), rng.uniform(0.01, 1.0))
        np.testing.assert_allclose(pc.estimates(), rule(pc.sum, pc.cnt, pc.infeasible), rtol=1e-12)
