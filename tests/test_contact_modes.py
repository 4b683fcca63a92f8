"""contact.modes: the mode rows cut off no state or input of a step. Checked on points found
independently of the rows' derivation: every binary combination of a one-step cart-pole MIQP
solved as a QP (brute force, with and without a linear term), and LCP steps of the humanoid
from simulated states with random inputs; each point, mapped by ``canonical``, satisfies the
step's rows and the mode rows with its state and input unchanged, and the brute-force optimum
over the kept combinations equals the one over all 2^nf."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from contactmip.contact import (CartPoleConfig, ContactError, Simulator, add_horizon, cartpole,
                                humanoid, lqr, to_vector)
from contactmip.contact.modes import canonical, friction_groups, mode_cuts
from contactmip.mip import Constraint, Model
from contactmip.mip.convex import solve_relaxation

STATES = [np.array([1.0, np.arcsin(0.4995), 1.0, 1.0]), np.array([1.0, 0.3, 2.0, 3.0]),
          np.array([-1.0, -np.arcsin(0.499), -0.5, -2.0])]


def one_step(cm, x0, g, cuts: bool):
    """The horizon-1 MIQP of ``add_horizon`` (cost dx1'Q dx1 + g'dx1 + du'R du), with or
    without the mode rows on its binaries."""
    sim = Simulator(cm, relinearize=False, x_lin=x0)
    m = Model("modes-test", problem_class="contact")
    hz = add_horizon(m, sim.lcs, x0, 1, contact_model=cm)
    m.add_cost_quadform(hz.x[1] - cm.x_star, cm.Q)
    m.add_cost_quadform(hz.u - cm.u_star, cm.R)
    m.add_cost_linear(g @ (hz.x[1] - cm.x_star))
    if cuts:
        C, lo, hi = mode_cuts(sim.lcs)
        m.add(Constraint(C @ hz.z[0], lo, hi), name="modes")
    return m.compile(), hz, sim.lcs


def mapped(std, hz, lcs, x):
    """``x`` with its forces and binaries replaced by ``canonical``'s."""
    w, y = x[hz.w.idx[0]], lcs.gaps(x[hz.x.idx[1]], x[hz.w.idx[0]])
    wc, zc = canonical(lcs, w, y)
    out = x.copy()
    out[hz.w.idx[0]], out[hz.z.idx[0]] = wc, zc
    return out, zc


def test_cut_rows_shape_and_counts():
    cm = humanoid()
    lcs = cm.lcs(cm.x_star)
    C, lo, hi = mode_cuts(lcs)
    assert C.shape == (2 * 4 + 11, lcs.nf)
    groups = friction_groups(lcs)
    assert len(groups) == 4
    for cn, bp, bm, lam in groups:  # the names agree with the indices read from the rows
        contact = lcs.pair_names[cn][3:-1]
        assert lcs.pair_names[bp] == f"beta+[{contact}]" and lcs.pair_names[bm] == f"beta-[{contact}]"
        assert lcs.pair_names[lam] == f"lam[{contact}]"
    # a contact keeps 5 of its 16 combinations, a joint 3 of its 4
    for cols, count in ((list(groups[0]), 5), ([lcs.slices["jlo"].start, lcs.slices["jhi"].start], 3)):
        rows = C[:, cols].any(axis=1)
        kept = 0
        for bits in itertools.product((0, 1), repeat=len(cols)):
            r = C[np.ix_(rows, cols)] @ np.array(bits, float)
            kept += bool(((r >= lo[rows]) & (r <= hi[rows])).all())
        assert kept == count


@pytest.mark.parametrize("x0", STATES)
def test_bruteforce_every_combination_maps_into_the_kept_ones(x0):
    cm = cartpole(CartPoleConfig())
    g = np.random.default_rng(int(10 * x0[0]) % 7).normal(size=cm.nx) * 20
    for lin in (np.zeros(cm.nx), g):
        std, hz, lcs = one_step(cm, x0, lin, cuts=False)
        cut_std, _, _ = one_step(cm, x0, lin, cuts=True)
        zc = hz.z.idx.reshape(-1)
        best, best_kept, feasible, outside = np.inf, np.inf, 0, 0
        for bits in itertools.product((0.0, 1.0), repeat=zc.size):
            sol = solve_relaxation(std, fix=dict(zip(zc.tolist(), bits)))
            if sol.status != "optimal" or not std.satisfied(sol.x, 1e-6):
                continue
            feasible += 1
            point, z = mapped(std, hz, lcs, sol.x)
            # same state and input, a point of the rows and of the mode rows
            assert max(cut_std.residuals(point).values()) <= 1e-6
            assert abs(cut_std.objective(point) - sol.objective) <= 1e-7 * (1 + abs(sol.objective))
            best = min(best, sol.objective)
            if max(cut_std.residuals(sol.x).values()) <= 1e-6:
                best_kept = min(best_kept, sol.objective)
            else:
                outside += 1
        assert feasible >= 4 and outside >= 2  # several modes, some cut off: not vacuous
        assert np.isfinite(best) and best_kept == pytest.approx(best, rel=1e-6, abs=1e-9)


def test_points_with_both_friction_weights_and_a_free_multiplier_map_back():
    """Points an LCP solver would not return, made from the brute-force optima: both friction
    weights raised equally at a sticking contact, the sliding multiplier of a separated contact
    raised; where that is still a point of the rows without the mode rows, the map takes it
    into them."""
    cm = cartpole(CartPoleConfig())
    std0, hz, lcs = one_step(cm, STATES[0], np.zeros(cm.nx), cuts=False)
    std, _, _ = one_step(cm, STATES[0], np.zeros(cm.nx), cuts=True)
    zc = hz.z.idx.reshape(-1)
    made = 0
    for bits in itertools.product((0.0, 1.0), repeat=zc.size):
        sol = solve_relaxation(std0, fix=dict(zip(zc.tolist(), bits)))
        if sol.status != "optimal" or not std0.satisfied(sol.x, 1e-6):
            continue
        x1, w = sol.x[hz.x.idx[1]], sol.x[hz.w.idx[0]].copy()
        y = lcs.gaps(x1, w)
        for cn, bp, bm, lam in friction_groups(lcs):
            if w[cn] > 1e-6 and w[lam] < 1e-9 and y[lam] > 1e-6:
                w[bp] += y[lam] / 4
                w[bm] += y[lam] / 4
            elif w[cn] < 1e-9:
                w[lam] = 0.5 * lcs.w_max[lam]
        point = sol.x.copy()
        point[hz.w.idx[0]] = w
        point[hz.z.idx[0]] = lcs.mode(w, lcs.gaps(x1, w))
        if max(std0.residuals(point).values()) > 1e-6:
            continue
        made += max(std.residuals(point).values()) > 1e-6  # outside the mode rows as made
        out, _ = mapped(std, hz, lcs, point)
        assert max(std.residuals(out).values()) <= 1e-6
    assert made > 0


def test_lcp_steps_of_the_humanoid_satisfy_the_mode_rows():
    """Simulated states, random inputs: each LCP step (a point of the step's rows) with
    ``canonical``'s binaries satisfies the mode rows and the big-M rows of the step."""
    cm = humanoid()
    L = lqr(cm)
    rng = np.random.default_rng(4)
    x0 = cm.x_star.copy()
    x0[cm.n:cm.n + 3] = [0.6, 0.0, 1.2]
    X = Simulator(cm, dt=0.01, relinearize=True).rollout(x0, L, 40).x
    checked, modes = 0, set()
    for x in X[::5]:
        std, hz, lcs = one_step(cm, x, np.zeros(cm.nx), cuts=True)
        for u in [cm.clip_input(L(x))] + [rng.uniform(cm.u_lo, cm.u_hi) for _ in range(3)]:
            try:
                x1, w, _ = lcs.solve(x, u)
            except ContactError:
                continue
            wc, z = canonical(lcs, w, lcs.gaps(x1, w))
            point = to_vector({hz.x: np.vstack([x, x1]), hz.u: u[None], hz.w: wc[None],
                               hz.z: z[None].astype(float)}, std.n)
            res = std.residuals(point)
            if res["bounds"] > 1e-7:  # the step left the MIQP's velocity box: not a point of it
                continue
            assert res["rows"] <= 1e-6, res
            modes.add(tuple(z[:16]))
            checked += 1
    assert checked >= 12 and len(modes) >= 3
