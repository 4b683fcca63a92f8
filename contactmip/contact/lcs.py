"""One time step of the contact dynamics as a linear complementarity system (thesis 5.3.1).

At a linearisation point ``(q0, v0)`` with step ``h``, the next state ``x+ = (q+, v+)``, the input
``u`` and the force variables ``w >= 0`` satisfy the linear dynamics rows (eq. 5.1)::

    H (v+ - v) = h (B u + c0 + Cq (q - q0) + Cv (v - v0) + G w)        c = -n(q, v), linearised
    q+ - q     = h v+

written as ``Ex x+ + Fx x + Fu u + Fw w = e0``, and the complementarity ``0 <= w _|_ y >= 0`` with
gaps affine in the next state and the forces, ``y = Yx x+ + Yw w + y0`` (eq. 5.3). The force
vector is laid out by kind (``LCS.slices``)::

    cn    normal force per contact            _|_  phi0 + Jn (q+ - q0)          (5.3a)
    beta  friction weights, 2 per contact     _|_  lambda + (+-t)' J v+          (5.3b)
    lam   sliding speed per contact           _|_  mu cn - beta+ - beta-         (5.3c)
    jlo   lower joint-limit force per joint   _|_  q+ - q_lo
    jhi   upper joint-limit force per joint   _|_  q_hi - q+

All forces are in units of the total weight ``m g`` (``G`` carries the factor), as in LCPSim.jl.
``H, c0, Cq, Cv`` and the Jacobians are evaluated at the linearisation point. The bias is taken
at the step's current state, as eq. 5.1a writes it (``bias="explicit"``, the default); LCPSim.jl
linearised it in the next state (``bias="implicit"``), which puts ``h Cv + h^2 Cq`` into the
matrix the forces see: that matrix is then no longer symmetric positive definite, the LCP loses
the copositive-plus structure under which Lemke's method is guaranteed to end with a solution
(Stewart-Trinkle), and the humanoid's steps do end in ray termination. The simulator eliminates
``x+`` to get one LCP (position-type gaps divided by ``h``, which leaves its solutions unchanged
and gives the Stewart-Trinkle form); the horizon writes the same rows into a MIQP; so a
trajectory of either is feasible for the other, up to the LCP solver's tolerance.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidStateError
from .lcp import LCPResult, lemke

KINDS = ("cn", "beta", "lam", "jlo", "jhi")


@dataclass
class LCS:
    """Matrices of one time step; see the module docstring for their meaning."""

    x_lin: np.ndarray
    dt: float
    Ex: np.ndarray
    Fx: np.ndarray
    Fu: np.ndarray
    Fw: np.ndarray
    e0: np.ndarray
    Yx: np.ndarray
    Yw: np.ndarray
    y0: np.ndarray
    slices: dict[str, slice]
    w_max: np.ndarray  # upper bound of every force variable (lower bounds are 0)
    pair_names: list[str]  # one name per force variable / complementarity pair
    _lu: tuple = field(default=None, repr=False)  # cached (P, M)

    @property
    def nx(self) -> int:
        return self.Ex.shape[0]

    @property
    def nf(self) -> int:
        return self.Yw.shape[0]

    def _factor(self):
        # numpy's solve: scipy's lu_solve was measured 1000x slower on these tiny systems here
        if self._lu is None:
            P = -np.linalg.solve(self.Ex, self.Fw)
            self._lu = (P, self.Yx @ P + self.Yw)
        return self._lu

    @property
    def P(self) -> np.ndarray:
        """``d x+ / d w``: how the forces move the next state."""
        return self._factor()[0]

    @property
    def M(self) -> np.ndarray:
        """LCP matrix ``Yx P + Yw`` (constant for this linearisation)."""
        return self._factor()[1]

    def free_state(self, x, u) -> np.ndarray:
        """Next state with all forces zero."""
        return np.linalg.solve(self.Ex, self.e0 - self.Fx @ x - self.Fu @ u)

    @property
    def row_scale(self) -> np.ndarray:
        """1/h on position-type gaps (normal, joint limits), 1 elsewhere: the LCP's row scaling."""
        d = np.ones(self.nf)
        for k in ("cn", "jlo", "jhi"):
            d[self.slices[k]] = 1.0 / self.dt
        return d

    def lcp(self, x, u) -> tuple[np.ndarray, np.ndarray]:
        """``(M, q)`` of the step's LCP in the force variables, ``y / d = M w + q`` with ``d``
        the :attr:`row_scale` (same solutions as ``y = Yx x+ + Yw w + y0 >= 0 _|_ w``)."""
        d = self.row_scale
        return d[:, None] * self.M, d * (self.Yx @ self.free_state(x, u) + self.y0)

    def solve(self, x, u, solver=lemke) -> tuple[np.ndarray, np.ndarray, LCPResult]:
        """Next state and forces of one step: ``(x+, w, lcp result)``."""
        M, q = self.lcp(x, u)
        res = solver(M, q)
        return self.free_state(x, u) + self.P @ res.z, res.z, res

    def gaps(self, x_next, w) -> np.ndarray:
        """The complementarity side ``y`` of each force variable."""
        return self.Yx @ x_next + self.Yw @ w + self.y0

    def dynamics_residual(self, x, u, x_next, w) -> np.ndarray:
        return self.Ex @ x_next + self.Fx @ x + self.Fu @ u + self.Fw @ w - self.e0

    @staticmethod
    def mode(w, y) -> np.ndarray:
        """Binary of each pair as in ``Model.complementarity``: 1 where the force side is active
        (gap y = 0), 0 where the force is zero; ties go to whichever side is smaller."""
        return (np.asarray(w) > np.asarray(y)).astype(np.int8)


def linearize(model, x_lin: np.ndarray, dt: float, bias: str = "explicit") -> LCS:
    """The LCS of ``model`` at ``x_lin`` with step ``dt`` (thesis eqs. 5.1-5.3); ``bias`` is
    ``"explicit"`` (eq. 5.1a, default) or ``"implicit"`` (LCPSim.jl), see the module doc."""
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidStateError(f"time step must be positive and finite, got {dt}")
    if bias not in ("explicit", "implicit"):
        raise InvalidStateError(f"bias must be 'explicit' or 'implicit', not {bias!r}")
    robot, n, h = model.robot, model.n, float(dt)
    q0, v0 = x_lin[:n], x_lin[n:]
    H = robot.mass_matrix(q0)
    n0 = robot.bias(q0, v0)
    dn_dq, dn_dv = robot.bias_derivatives(q0, v0)
    c0, Cq, Cv = -n0, -dn_dq, -dn_dv
    W = robot.weight

    pairs = model.contacts
    nc, nl = len(pairs), model.limited.size
    if nc:
        J = robot.point_jacobians(q0, [c.point for c in pairs])  # (nc, 2, n)
        p = robot.point_positions(q0, [c.point for c in pairs])
        nrm = np.array([c.surface.normal for c in pairs])
        tan = np.array([c.surface.tangent for c in pairs])
        Jn = np.einsum("ki,kin->kn", nrm, J)
        Jt = np.einsum("ki,kin->kn", tan, J)
        phi0 = np.einsum("ki,ki->k", p - np.array([c.surface.point for c in pairs]), nrm)
        mu = np.array([c.surface.mu for c in pairs])
    else:
        Jn = Jt = np.zeros((0, n))
        phi0 = mu = np.zeros(0)
    fr = np.flatnonzero(mu > 0)  # frictionless contacts have no beta / lam pairs
    nk = fr.size
    sizes = {"cn": nc, "beta": 2 * nk, "lam": nk, "jlo": nl, "jhi": nl}
    slices, start = {}, 0
    for k in KINDS:
        slices[k] = slice(start, start + sizes[k])
        start += sizes[k]
    nf = start
    Jbeta = np.empty((2 * nk, n))  # friction directions +t, -t per frictional contact
    Jbeta[0::2], Jbeta[1::2] = Jt[fr], -Jt[fr]
    E = np.zeros((nl, n))
    E[np.arange(nl), model.limited] = 1.0
    G = W * np.vstack([Jn, Jbeta, np.zeros((nk, n)), E, -E]).T  # (n, nf)

    I, Z = np.eye(n), np.zeros((n, n))
    if bias == "explicit":  # H v+ - (H + h Cv) v - h Cq q = ...
        Ex = np.block([[Z, H], [I, -h * I]])
        Fx = np.block([[-h * Cq, -H - h * Cv], [-I, Z]])
    else:  # (H - h Cv) v+ - h Cq q+ - H v = ...
        Ex = np.block([[-h * Cq, H - h * Cv], [I, -h * I]])
        Fx = np.block([[Z, -H], [-I, Z]])
    Fu = np.vstack([-h * model.B, np.zeros((n, model.nu))])
    Fw = np.vstack([-h * G, np.zeros((n, nf))])
    e0 = np.concatenate([h * (c0 - Cq @ q0 - Cv @ v0), np.zeros(n)])

    Yx = np.zeros((nf, 2 * n))
    Yw = np.zeros((nf, nf))
    y0 = np.zeros(nf)
    s = slices
    Yx[s["cn"], :n] = Jn
    y0[s["cn"]] = phi0 - Jn @ q0
    Yx[s["beta"], n:] = Jbeta
    Yw[s["beta"], s["lam"]] = np.repeat(np.eye(nk), 2, axis=0)
    Yw[s["lam"], s["cn"]] = np.diag(mu)[fr]
    Yw[s["lam"], s["beta"]] = -np.repeat(np.eye(nk), 2, axis=1)
    Yx[s["jlo"], :n] = E
    y0[s["jlo"]] = -model.q_lo[model.limited]
    Yx[s["jhi"], :n] = -E
    y0[s["jhi"]] = model.q_hi[model.limited]

    fb = model.forces
    w_max = np.concatenate([np.full(nc, fb.normal), np.repeat(mu[fr] * fb.normal, 2),
                            np.full(nk, fb.speed), np.full(2 * nl, fb.joint)])
    names = ([f"cn[{c.name}]" for c in pairs]
             + [f"beta{sg}[{pairs[i].name}]" for i in fr for sg in "+-"]
             + [f"lam[{pairs[i].name}]" for i in fr]
             + [f"jlo[{robot.joint_names[j]}]" for j in model.limited]
             + [f"jhi[{robot.joint_names[j]}]" for j in model.limited])
    return LCS(np.array(x_lin, float), h, Ex, Fx, Fu, Fw, e0, Yx, Yw, y0, slices, w_max, names)
