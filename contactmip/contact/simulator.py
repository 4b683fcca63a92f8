"""Time stepping with one LCP per step (Stewart-Trinkle, thesis 5.3.1).

Two plants share the code: ``relinearize=False`` keeps one :class:`~.lcs.LCS` (the optimiser's
model, linearised once, by default at the rollout's initial state), so its trajectories satisfy
the horizon's MIQP rows; ``relinearize=True`` builds the LCS at every visited state (the "real"
plant used for closed-loop evaluation).

The re-linearised plant linearises each gap over one step, so its states may sit inside a
surface by an error that grows with the step (for the cart-pole's tip on a circle of radius l,
about l (h thetadot)^2 / 2). A rollout checks every state it produces: a state that is not
finite, or a contact deeper than ``max_penetration`` (default 10x the model's tolerance, the
depth at which ``ContactEnv`` and the DAgger rollouts stop), is a :class:`SimulationError`
naming the step, instead of a trajectory that passes its own LCP checks but is physically
meaningless (a 10 s step put the cart-pole's tip 5e6 m into a wall).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactmip.outcome import Check, Report

from .errors import InvalidStateError, PenetrationError, SimulationError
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

    def verify(self, tol: float = 1e-6) -> Report:
        """Independent re-check of every step (complementarity, eqs. 5.3a-5.3c): worst negative force
        ``force``, worst negative gap ``gap`` and worst ``|min(w, y)|`` ``complementarity``,
        each against ``tol`` (forces in units of the weight, gaps in m)."""
        worst = {"force": float(max(0.0, -self.w.min(initial=0.0))),
                 "gap": float(max(0.0, -self.y.min(initial=0.0))),
                 "complementarity": float(np.abs(np.minimum(self.w, self.y)).max(initial=0.0))}
        return Report(tuple(Check(k, bool(v <= tol), v, tol) for k, v in worst.items()),
                      subject=f"{len(self)}-step trajectory")


class Simulator:
    """``step(x, u)`` and ``rollout(x0, controller, steps)`` on a :class:`ContactModel`."""

    def __init__(self, model, dt: float | None = None, relinearize: bool = True,
                 x_lin=None, solver=lemke, max_penetration: float | None = None):
        self.model = model
        self.dt = model.dt if dt is None else float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InvalidStateError(f"time step must be positive and finite, got {dt}")
        self.max_penetration = (10 * model.penetration_tol if max_penetration is None
                                else float(max_penetration))
        if not self.max_penetration >= 0:
            raise InvalidStateError(f"max_penetration must be >= 0, got {max_penetration}")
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

        The re-linearised plant's own states may sit slightly inside a surface (module doc), so
        rollouts check the given state against the model's tolerance at their first step only,
        and the states they produce against ``max_penetration``.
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
        """Simulate ``steps`` steps with ``u = controller(x)`` (zero input when None); every
        produced state is checked (module doc)."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise InvalidStateError(f"steps must be an integer >= 0, not {steps!r}")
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
            self._check_produced(x, k + 1)
        return Trajectory(self.dt, X, U, Wf, Y, Z, lcs0.pair_names, lcs0.slices,
                          m.robot.weight, self.relinearize)

    def _check_produced(self, x, k: int) -> None:
        m, t = self.model, f"step {k} (t = {k * self.dt:.4g} s)"
        if not np.isfinite(x).all():
            raise SimulationError(f"{m.name}: {t} gave a state that is not finite; use a smaller "
                                  f"time step than {self.dt:g} s")
        if self.relinearize and m.contacts:
            g = m.gaps(x)
            i = int(np.argmin(g))
            if -g[i] > self.max_penetration:
                raise SimulationError(
                    f"{m.name}: after {t} contact {m.contacts[i].name} is {-g[i]:.3g} m inside "
                    f"its surface, beyond the limit {self.max_penetration:g} m (the plant "
                    f"linearises the gap over one step of {self.dt:g} s); use a smaller time step")
