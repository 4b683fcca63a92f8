"""The trajectory optimiser's constraints over a horizon as MIQP rows (thesis eq. 5.4).

:func:`add_horizon` adds, for steps ``l = 0..N-1`` of one fixed :class:`~.lcs.LCS`, the dynamics
rows (eq. 5.1) and one complementarity pair per force variable (eq. 5.3) through
``Model.complementarity`` (eq. 5.5, big-M from interval arithmetic). The cost is left to the
caller (``x' Q x + u' R u`` and the terminal ``x_N' S x_N`` on ``horizon.x`` and ``horizon.u``).

Bounds, each finite because big-M needs it (the tighter, the smaller M):

- ``x[0]`` is fixed to ``x0`` (lower = upper bound);
- velocities ``|v| <= model.v_max`` (per model config, with its provenance there);
- positions: the URDF joint limits intersected with what the velocity bound lets the state reach
  from ``x0`` in ``l`` steps, ``|q_l - q_0| <= l h v_max`` (implied by ``q+ - q = h v+``);
- inputs: the effort limits;
- forces: ``0 <= w <= lcs.w_max`` (:class:`~.model.ForceBounds`, LCPSim.jl's numbers).

With ``bounds="reach"`` these boxes are then tightened step by step from ``x0`` by
:func:`~.reach.reach` (state, force and gap bounds from one-step LPs, thesis 5.3.2), and the
binaries of pairs that cannot switch are fixed; ``gap_vars=True`` also gives every gap its own
column, bounded by the gap's proven interval, so that big-M is that interval rather than interval
arithmetic over the state box.

``mode_rows=True`` adds at every step the contact-mode rows of :func:`~.modes.mode_cuts`
(Stewart-Trinkle's five modes per frictional contact, one active limit per joint). They cut off
no ``(x, u)`` of the horizon, only binary combinations whose points become points of kept ones
once their friction weights are reduced (:mod:`.modes`); so they keep the optimum of any cost on
``x`` and ``u`` alone, as eq. 5.4's is (a cost on the forces would need the argument again).
Warm starts then carry the reduced forces and :func:`~.modes.canonical` binaries.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from contactmip.mip.expr import Constraint, Var

from .errors import InvalidStateError, StateBoundsError
from .lcs import LCS
from .model import LIMIT_TOL
from .modes import canonical, mode_cuts
from .reach import FREE, Reach, reach as reach_bounds

BOUNDS = ("box", "reach")


@dataclass
class Horizon:
    """Variables of a horizon: ``x (N+1, nx)``, ``u (N, nu)``, forces ``w (N, nf)`` and the
    binaries ``z (N, nf)``, one per complementarity pair (``z = 1``: gap zero, force free)."""

    lcs: LCS
    N: int
    x: Var
    u: Var
    w: Var
    z: Var
    bounds: dict  # Var name -> (lb, ub) arrays as given to the model
    gaps: Var | None = None  # (N, nf) gap columns, with ``gap_vars``
    reach: Reach | None = None  # the tightening, with ``bounds="reach"``
    mode_rows: bool = False  # the contact-mode rows of each step (module doc)

    def force(self, kind: str) -> Var:
        """The force variables of one kind (``cn``, ``beta``, ``lam``, ``jlo``, ``jhi``)."""
        return self.w[:, self.lcs.slices[kind]]

    def binary_assignment(self, traj) -> dict[Var, np.ndarray]:
        """Binaries only, from the contact modes of a simulated trajectory (a partial warm start)."""
        self._check(traj)
        return {self.z: self._modes(traj)[1]}

    def assignment(self, traj, tol: float = 1e-7) -> dict[Var, np.ndarray]:
        """Values of every horizon variable from a simulated trajectory (a full warm start).

        Raises :class:`StateBoundsError` naming the first value outside its bounds (by more
        than ``tol``), since such a warm start cannot be feasible.
        """
        self._check(traj)
        N = self.N
        w, z, y = self._modes(traj)
        values = {self.x: traj.x[: N + 1], self.u: traj.u[:N], self.w: w, self.z: z}
        if self.gaps is not None:
            values[self.gaps] = np.maximum(y, 0.0)
        for var, val in values.items():
            lb, ub = self.bounds[var.name]
            out = (val < lb - tol) | (val > ub + tol)
            if out.any():
                k, i = np.argwhere(out)[0]
                raise StateBoundsError(f"horizon value {var.name}[{k},{i}] = {val[k, i]:.6g} is "
                                       f"outside its bounds [{lb[k, i]:.6g}, {ub[k, i]:.6g}]")
        return values

    def _modes(self, traj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forces, binaries and gaps of the first ``N`` steps: the simulator's, or with
        ``mode_rows`` the reduced forces and canonical binaries (:func:`~.modes.canonical`)."""
        N = self.N
        w, y, z = traj.w[:N], traj.y[:N], np.asarray(traj.z[:N], dtype=float)
        if not self.mode_rows:
            return w, z, y
        w, z = (np.array(a) for a in zip(*(canonical(self.lcs, wk, yk) for wk, yk in zip(w, y))))
        return w, z.astype(float), y + (w - traj.w[:N]) @ self.lcs.Yw.T

    def _check(self, traj):
        if len(traj) < self.N:
            raise InvalidStateError(f"trajectory has {len(traj)} steps, the horizon needs {self.N}")
        if traj.w.shape[1] != self.lcs.nf:
            raise InvalidStateError(f"trajectory has {traj.w.shape[1]} force variables per step, "
                                    f"the horizon {self.lcs.nf}")
        x0 = self.bounds[self.x.name][0][0]
        if not np.allclose(traj.x[0], x0, rtol=0, atol=1e-9):
            raise InvalidStateError("trajectory does not start at the horizon's x0")


def to_vector(assignment: dict[Var, np.ndarray], n: int) -> np.ndarray:
    """A full column vector from an assignment; every column must be assigned."""
    x = np.full(n, np.nan)
    for var, val in assignment.items():
        x[var.idx.reshape(-1)] = np.asarray(val, dtype=float).reshape(-1)
    if np.isnan(x).any():
        raise InvalidStateError(f"{int(np.isnan(x).sum())} of {n} columns are not assigned")
    return x


def add_horizon(model, lcs: LCS, x0, N: int, contact_model=None, name: str = "h",
                bounds: str = "box", gap_vars: bool = False, mode_rows: bool = False) -> Horizon:
    """Add ``N`` steps of ``lcs`` from ``x0`` to the mixed-integer ``model`` (see module doc).

    ``contact_model`` (the :class:`~.model.ContactModel` the LCS came from) supplies the state
    and input bounds; it must be given. ``bounds`` is ``"box"`` or ``"reach"`` (module doc);
    ``gap_vars`` (with ``"reach"``) adds the bounded gap columns; ``mode_rows`` the
    contact-mode rows (module doc).
    """
    cm = contact_model
    if cm is None:
        raise InvalidStateError("add_horizon needs the contact model for its bounds")
    if N < 1:
        raise InvalidStateError(f"horizon length must be >= 1, got {N}")
    if bounds not in BOUNDS:
        raise InvalidStateError(f"bounds must be one of {BOUNDS}, not {bounds!r}")
    if gap_vars and bounds != "reach":
        raise InvalidStateError("gap_vars needs bounds='reach' (the gaps' proven intervals)")
    x0 = cm.check_state(x0)
    n, nx, nf, h = cm.n, cm.nx, lcs.nf, lcs.dt
    q0 = x0[:n]
    out = (q0 < cm.q_lo - LIMIT_TOL) | (q0 > cm.q_hi + LIMIT_TOL)  # check_state's tolerance
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise StateBoundsError(f"x0: {cm.state_names[i]} = {q0[i]:.6g} outside the joint limits")
    steps = np.arange(N + 1)[:, None]
    q_lb = np.maximum(cm.q_lo, q0 - steps * h * cm.v_max)
    q_ub = np.minimum(cm.q_hi, q0 + steps * h * cm.v_max)
    x_lb = np.hstack([q_lb, np.tile(-cm.v_max, (N + 1, 1))])
    x_ub = np.hstack([q_ub, np.tile(cm.v_max, (N + 1, 1))])
    x_lb[0], x_ub[0] = x0, x0
    u_lb, u_ub = np.tile(cm.u_lo, (N, 1)), np.tile(cm.u_hi, (N, 1))
    w_lb, w_ub = np.zeros((N, nf)), np.tile(lcs.w_max, (N, 1))
    R = None
    if bounds == "reach":
        R = reach_bounds(lcs, x0, N, x_lb, x_ub, u_lb, u_ub, w_ub)
        x_lb, x_ub, w_ub = R.x_lb, R.x_ub, R.w_ub
    x = model.add_vars((N + 1, nx), lb=x_lb, ub=x_ub, name=f"{name}.x")
    u = model.add_vars((N, cm.nu), lb=u_lb, ub=u_ub, name=f"{name}.u")
    w = model.add_vars((N, nf), lb=w_lb, ub=w_ub, name=f"{name}.w")

    I = sp.identity(N, format="csr")
    xn, xc, uf, wf = x[1:].flatten(), x[:-1].flatten(), u.flatten(), w.flatten()
    dyn = (sp.kron(I, lcs.Ex) @ xn + sp.kron(I, lcs.Fx) @ xc + sp.kron(I, lcs.Fu) @ uf
           + sp.kron(I, lcs.Fw) @ wf)
    model.add(dyn == np.tile(lcs.e0, N), name=f"{name}.dynamics")
    gaps = sp.kron(I, lcs.Yx) @ xn + sp.kron(I, lcs.Yw) @ wf + np.tile(lcs.y0, N)
    g = None
    if gap_vars:
        g = model.add_vars((N, nf), lb=R.gap_lb, ub=R.gap_ub, name=f"{name}.gap")
        model.add(g.flatten() - gaps == 0.0, name=f"{name}.gaps")
        gaps = g.flatten()
    z = model.complementarity(gaps, wf, name=f"{name}.contact").reshape(N, nf)
    z_lb, z_ub = np.zeros((N, nf)), np.ones((N, nf))
    if R is not None:
        fixed = R.z_fixed != FREE
        z_lb[fixed] = z_ub[fixed] = R.z_fixed[fixed]
        model.set_bounds(z, z_lb, z_ub)
    C, c_lo, c_hi = mode_cuts(lcs)
    if mode_rows and C.shape[0]:
        model.add(Constraint(sp.kron(I, sp.csr_array(C)) @ z.flatten(), np.tile(c_lo, N),
                             np.tile(c_hi, N)), name=f"{name}.modes")
    box = {x.name: (x_lb, x_ub), u.name: (u_lb, u_ub), w.name: (w_lb, w_ub), z.name: (z_lb, z_ub)}
    if g is not None:
        box[g.name] = (R.gap_lb, R.gap_ub)
    return Horizon(lcs, N, x, u, w, z, box, g, R, bool(mode_rows))
