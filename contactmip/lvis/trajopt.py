"""Trajectory optimisation from one state (thesis eq. 5.4) with simulated warm starts (5.3.2).

    J*(x0) = min  sum_{l=1..N} [ x_l' Q x_l + u_l' R u_l ] + x_N' S x_N
             s.t. the contact model's dynamics and complementarity rows (eqs. 5.1, 5.3, 5.5)

in deviations from the model's nominal state and input, with S the LQR cost-to-go. The model is
linearised once at x0 for the whole horizon, as in the original. Any controller simulated for N
steps on that same linear model gives a feasible point (5.3.2): its cost is an upper bound and
its contact modes a binary warm start.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from contactmip.contact import (ContactError, ContactModel, Horizon, LCPFailure, Simulator,
                                add_horizon)
from contactmip.contact.lqr import LQR, lqr
from contactmip.mip import Model

from .errors import NoContactModeError


@dataclass
class TrajOpt:
    """The MIQP of eq. 5.4 from one state, and what is needed to warm-start and check it."""

    model: Model
    horizon: Horizon
    contact_model: ContactModel
    x0: np.ndarray
    S: np.ndarray
    simulator: Simulator  # fixed linearisation at x0: the optimiser's own model

    def cost(self, x: np.ndarray, u: np.ndarray) -> float:
        """Eq. 5.4's cost of states x[0..N] and inputs u[0..N-1] (x[0] carries no cost)."""
        cm = self.contact_model
        dx, du = x[1:] - cm.x_star, u - cm.u_star
        return float(np.einsum("ki,ij,kj->", dx, cm.Q, dx) + np.einsum("ki,ij,kj->", du, cm.R, du)
                     + dx[-1] @ self.S @ dx[-1])

    def simulate(self, controller: Callable[[np.ndarray], np.ndarray]):
        """N steps of a controller on the optimiser's own linear model, or None if the rollout
        leaves the horizon's bounds, a step's LCP has no solution Lemke can verify, or the
        controller finds no feasible contact mode on the way (then it is no feasible warm
        start)."""
        try:
            traj = self.simulator.rollout(self.x0, controller, self.horizon.N)
            values = self.horizon.assignment(traj)
        except (ContactError, LCPFailure, NoContactModeError):
            return None
        return traj, values, self.cost(traj.x, traj.u)

    def best_warm_start(self, controllers: dict[str, Callable]):
        """The cheapest feasible simulated rollout among ``controllers`` (thesis 5.3.2):
        (name, {Var: values}, cost, {name: cost of each})."""
        costs, best = {}, None
        for name, ctrl in controllers.items():
            sim = self.simulate(ctrl)
            costs[name] = np.inf if sim is None else sim[2]
            if sim is not None and (best is None or sim[2] < best[2]):
                best = (name, sim[1], sim[2])
        if best is None:
            return None, None, np.inf, costs
        return best[0], best[1], best[2], costs


def mode_rows_default(cm: ContactModel) -> bool:
    """Mode rows where they were measured to pay (docs/tuning.md, "Horizon MIQP: Stewart-Trinkle
    mode rows"): one-input models (the cart-pole with friction; without friction it has none);
    not the humanoid, where they halved no gap and cost bnb 4x in nodes per second."""
    return cm.nu == 1


def build_trajopt(cm: ContactModel, x0, N: int | None = None, lqr_ctrl: LQR | None = None,
                  name: str = "trajopt", mode_rows: bool | None = None,
                  bounds: str = "box") -> TrajOpt:
    """Eq. 5.4 from ``x0`` for contact model ``cm`` (horizon and weights from its config);
    ``mode_rows``: ``add_horizon``'s contact-mode rows (the cost is on x and u only), None:
    :func:`mode_rows_default`; ``bounds``: ``add_horizon``'s variable bounds."""
    mode_rows = mode_rows_default(cm) if mode_rows is None else bool(mode_rows)
    N = cm.horizon if N is None else int(N)
    lqr_ctrl = lqr_ctrl or lqr(cm)
    x0 = cm.check_state(x0)
    sim = Simulator(cm, relinearize=False, x_lin=x0)
    m = Model(name, problem_class="contact")
    hz = add_horizon(m, sim.lcs, x0, N, contact_model=cm, mode_rows=mode_rows, bounds=bounds)
    Qd, Rd = np.diag(cm.Q), np.diag(cm.R)
    if np.allclose(cm.Q, np.diag(Qd)):  # separable: one square per entry (SCIP per-term epigraph)
        m.add_cost_squares(hz.x[1:] - cm.x_star, np.tile(Qd, N))
    else:
        for k in range(1, N + 1):
            m.add_cost_quadform(hz.x[k] - cm.x_star, cm.Q)
    if np.allclose(cm.R, np.diag(Rd)):
        m.add_cost_squares(hz.u - cm.u_star, np.tile(Rd, N))
    else:
        for k in range(N):
            m.add_cost_quadform(hz.u[k] - cm.u_star, cm.R)
    m.add_cost_quadform(hz.x[N] - cm.x_star, lqr_ctrl.S)
    return TrajOpt(m, hz, cm, x0, lqr_ctrl.S, sim)
