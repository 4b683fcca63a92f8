"""Time stepping with one LCP per step (Stewart-Trinkle, thesis 5.3.1).

Two plants share the code: ``relinearize=False`` keeps one :class:`~.lcs.LCS` (the optimiser's
model, linearised once, by default at the rollout's initial state), so its trajectories satisfy
the horizon's MIQP rows; ``relinearize=True`` builds the LCS at every visited state (the "real"
plant used for closed-loop evaluation).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import PenetrationError
from .lcp import lemke
from .lcs import LCS


@dataclass
class Step:
    """One step: next state, forces ``w``, gaps ``y`` and the contact mode ``z``."""

    x_next: np.ndarray
    w: np.ndarray
    y: np.ndarray
    z: np.ndarray
    pivots: int


@dataclass
class Trajectory:
    """States ``x[0..T]``, and per step inputs, forces, gaps and modes (see :class:`~.lcs.LCS`)."""

    dt: float
    x: np.ndarray
    u: np.ndarray
    w: np.ndarray
    y: np.ndarray
    z: np.ndarray
    pair_names: list[str]
    slices: dict[str, slice]
    weight: float  # the force unit, total weight [N]
    relinearized: bool

    def __len__(self) -> int:
        return self.u.shape[0]

    @property
    def t(self) -> np.ndarray:
        return self.dt * np.arange(self.x.shape[0])

    def head(self, steps: int) -> "Trajectory":
        """The first ``steps`` steps."""
        s = slice(0, steps)
        return Trajectory(self.dt, self.x[: steps + 1], self.u[s], self.w[s], self.y[s], self.z[s],
                          self.pair_names, self.slices, self.weight, self.relinearized)

    def normal_forces(self) -> np.ndarray:
        """Contact normal forces in newtons, (T, contacts)."""
        return self.weight * self.w[:, self.slices["cn"]]

    def verify(self) -> dict:
        """Independent re-check of every step: worst negative force, negative gap and
        complementarity product ``min(w, y)``."""
        return {"force": float(max(0.0, -self.w.min(initial=0.0))),
                "gap": float(max(0.0, -self.y.min(initial=0.0))),
                "complementarity": float(np.abs(np.minimum(self.w, self.y)).max(initial=0.0))}


class Simulator:
    """``step(x, u)`` and ``rollout(x0, controller, steps)`` on a :class:`ContactModel`."""

    def __init__(self, model, dt: float | None = None, relinearize: bool = True,
                 x_lin=None, solver=lemke):
        self.model = model
        self.dt = model.dt if dt is None else float(dt)
        self.relinearize = relinearize
        self.solver = solver
        self.lcs: LCS | None = None if x_lin is None else model.lcs(x_lin, self.dt)

    def _lcs_at(self, x) -> LCS:
        if self.relinearize:
            return self.model.lcs(x, self.dt)
        if self.lcs is None:
            self.lcs = self.model.lcs(x, self.dt)
        return self.lcs

    def step(self, x, u, check_penetration: bool = True) -> Step:
        """One step from a checked state and input (typed errors for NaN, limits, penetration).

        The re-linearised plant's own states may sit slightly inside a surface (the gap is
        linearised over one step, an O(h^2) error that the next step pushes back out), so
        rollouts check penetration of the initial state only.
        """
        x = self.model.check_state(x)
        u = self.model.check_input(u)
        lcs = self._lcs_at(x)
        if check_penetration and self.relinearize:
            self.model.check_penetration(x)
        elif check_penetration:  # the linearised gaps (normal rows only read positions)
            gap = lcs.Yx[lcs.slices["cn"]] @ x + lcs.y0[lcs.slices["cn"]]
            if (gap < -self.model.penetration_tol).any():
                i = int(np.argmin(gap))
                raise PenetrationError(f"{self.model.name}: contact {self.model.contacts[i].name} "
                                       f"penetrates by {-gap[i]:.4g} m in the linearised model")
        x_next, w, res = lcs.solve(x, u, self.solver)
        y = lcs.gaps(x_next, w)
        return Step(x_next, w, y, lcs.mode(w, y), res.pivots)

    def rollout(self, x0, controller=None, steps: int = 1) -> Trajectory:
        """Simulate ``steps`` steps with ``u = controller(x)`` (zero input when None)."""
        m = self.model
        x = m.check_state(x0)
        if not self.relinearize and self.lcs is None:
            self.lcs = m.lcs(x, self.dt)
        lcs0 = self._lcs_at(x)
        nf = lcs0.nf
        X = np.empty((steps + 1, m.nx))
        U = np.empty((steps, m.nu))
        Wf, Y = np.empty((steps, nf)), np.empty((steps, nf))
        Z = np.empty((steps, nf), dtype=np.int8)
        X[0] = x
        for k in range(steps):
            u = np.zeros(m.nu) if controller is None else controller(x)
            s = self.step(x, u, check_penetration=(k == 0))
            U[k], Wf[k], Y[k], Z[k] = u, s.w, s.y, s.z
            x = X[k + 1] = s.x_next
        return Trajectory(self.dt, X, U, Wf, Y, Z, lcs0.pair_names, lcs0.slices,
                          m.robot.weight, self.relinearize)
