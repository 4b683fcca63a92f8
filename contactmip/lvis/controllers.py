"""Online controllers of thesis 5.3.4 / 5.4.1, each ``u = controller(x)``.

- :class:`OneStep` is the one-step MIQP (horizon 1, the MPC step ``h``)::

      min_u  dx1' W dx1 + g' dx1 + du' R du    s.t. one step of the contact dynamics (5.1, 5.3)

  with the step linearised at the current state. Its structure (the contact modes and the index
  arrays of each) is built once; each tick only recomputes ``H(q)``, the bias, the contact
  Jacobians and gaps at ``x`` and solves the modes. For one input, a mode fixes the forces as
  affine functions of ``u`` (active contacts: zero gap; sticking: zero tangential speed;
  sliding: friction on the cone's edge against the motion), every complementarity side, force,
  velocity and input bound becomes an interval of ``u``, and the cost a parabola on it: the
  minimum over the modes is the one-step MIQP's optimum, exactly (tested against
  ``contactmip.mip.solve`` on the same MIQP). Per contact the modes are free, stick, slide +t,
  slide -t (the four ways to satisfy its three complementarity pairs up to the value of the
  unused multiplier, which moves nothing).
- :class:`~.onestep.OneStepMIQP` is the same problem for any number of inputs (and joint-limit
  pairs), by branch and bound in one Session across ticks; :func:`one_step_solver` picks
  between the two by model (enumeration for one input without limit pairs, where it is faster)
  and says which in its ``method``.
- :func:`lvis_controller`: ``W = Q``, ``g = grad J_hat(x0)`` (the learned cost linearised at the
  current state; eq. of 5.3.4), :func:`mpc_lqr_controller`: ``W = Q + S``, ``g = 0``.
- :class:`PolicyController`: the policy net's output clipped to the effort limits (5.3.6).
- :class:`MIQPController`: the full N-step MIQP of eq. 5.4 at every tick (reference; seconds).
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from contactmip.contact import ContactModel
from contactmip.contact.lqr import LQR

from .errors import NoContactModeError
from .nets import NumpyMLP
from .onestep import OneStepMIQP

FREE, STICK, SLIDE_POS, SLIDE_NEG = 0, 1, 2, 3


@dataclass
class StepSolution:
    u: np.ndarray
    cost: float
    mode: tuple[int, ...]
    cn: np.ndarray  # normal forces per contact (units of total weight)
    ft: np.ndarray  # tangential friction forces per contact (same units)
    x1: np.ndarray


class OneStep:
    """The one-step contact MIQP of a model with one input, solved by its contact modes.

    Built once: the table of modes (per contact free / stick / slide +t / slide -t, keeping
    those with no more zero-gap and zero-slip equations than velocities) as selection arrays, so
    a tick solves every mode at once with batched 2x2-style solves and interval reductions.
    """

    method = "enumeration"

    def __init__(self, cm: ContactModel, dt: float | None = None, state_bounds: bool = True,
                 tol: float = 1e-9):
        if cm.nu != 1:
            raise NoContactModeError(f"{cm.name}: mode enumeration is written for one input, "
                                     f"the model has {cm.nu}; use MIQPController")
        if cm.limited.size:
            raise NoContactModeError(f"{cm.name}: joint-limit pairs are not enumerated")
        self.cm, self.h = cm, float(cm.dt if dt is None else dt)
        self.state_bounds, self.tol = state_bounds, tol
        self.points = [c.point for c in cm.contacts]
        self.nrm = np.array([c.surface.normal for c in cm.contacts])
        self.tan = np.array([c.surface.tangent for c in cm.contacts])
        self.spt = np.array([c.surface.point for c in cm.contacts])
        self.mu = np.array([c.surface.mu for c in cm.contacts])
        self.W = cm.robot.weight
        self.cn_max, self.lam_max = cm.forces.normal, cm.forces.speed
        self.B = cm.B[:, 0]
        n, nc = cm.n, len(self.points)
        self.n = n
        combos, kidx, alpha, beta, gamma, delta, used = [], [], [], [], [], [], []
        for combo in itertools.product((FREE, STICK, SLIDE_POS, SLIDE_NEG), repeat=nc):
            # unknown j: a force along Pn[:, k] * alpha + Pt[:, k] * beta; equation j: the row
            # gamma * (zero gap) + delta * (zero slip) of contact k
            unk = []
            for k, md in enumerate(combo):
                if md == FREE:
                    continue
                sign = {STICK: 0.0, SLIDE_POS: 1.0, SLIDE_NEG: -1.0}[md]
                unk.append((k, 1.0, sign * self.mu[k], 1.0, 0.0))
                if md == STICK:
                    unk.append((k, 0.0, 1.0, 0.0, 1.0))
            if len(unk) > n:  # more equations than velocities: generically no solution
                continue
            unk += [(0, 0.0, 0.0, 0.0, 0.0)] * (n - len(unk))
            combos.append(combo)
            used.append([j < sum(1 + (m == STICK) for m in combo if m != FREE) for j in range(n)])
            for lst, col in zip((kidx, alpha, beta, gamma, delta), zip(*unk)):
                lst.append(col)
        self.combos = combos
        self.kidx = np.array(kidx, dtype=int)  # (M, n)
        self.alpha, self.beta = np.array(alpha), np.array(beta)
        self.gamma, self.delta = np.array(gamma), np.array(delta)
        self.used = np.array(used)
        M = len(combos)
        c = np.array(combos)  # (M, nc)
        onehot = (self.kidx[:, None, :] == np.arange(nc)[None, :, None]) & self.used[:, None, :]
        self.S_cn = (onehot & (self.gamma[:, None, :] == 1.0)).astype(float)  # (M, nc, n)
        self.S_ft = onehot * self.beta[:, None, :]  # friction from each unknown
        self.slide = np.select([c == SLIDE_POS, c == SLIDE_NEG], [1.0, -1.0])  # (M, nc)
        self.pad = np.zeros((M, n, n))
        for m in range(M):
            for j in np.flatnonzero(~self.used[m]):
                self.pad[m, j, j] = 1.0
        self.v_max, self.q_lo, self.q_hi = cm.v_max, cm.q_lo, cm.q_hi

    def affine_step(self, x):
        """Next velocity ``v+ = a + b u + Pn cn + Pt ft`` of eq. 5.1 at the linearisation point
        ``x`` (where the bias derivatives drop out), and the gap data ``phi0, Jn, Jt``."""
        r, h, n = self.cm.robot, self.h, self.n
        q, v = x[:n], x[n:]
        Hinv = np.linalg.inv(r.mass_matrix(q))
        J = r.point_jacobians(q, self.points)
        p = r.point_positions(q, self.points)
        Jn = np.einsum("ki,kin->kn", self.nrm, J)
        Jt = np.einsum("ki,kin->kn", self.tan, J)
        phi0 = np.einsum("ki,ki->k", p - self.spt, self.nrm)
        a = v - h * Hinv @ r.bias(q, v)
        b = h * Hinv @ self.B
        Pn = (h * self.W) * Hinv @ Jn.T
        Pt = (h * self.W) * Hinv @ Jt.T
        return a, b, Pn, Pt, phi0, Jn, Jt

    def solve(self, x, Wq: np.ndarray, g: np.ndarray, R) -> StepSolution:
        """Minimise ``dx1' Wq dx1 + g' dx1 + R du^2`` over one step from ``x`` (module doc);
        ``R`` a number or the 1x1 input weight."""
        x = np.asarray(x, float)
        R = float(np.asarray(R, float).reshape(-1)[0])
        cm, h, n, tol = self.cm, self.h, self.n, self.tol
        a, b, Pn, Pt, phi0, Jn, Jt = self.affine_step(x)
        q = x[:n]
        k = self.kidx
        C = Pn.T[k] * self.alpha[..., None] + Pt.T[k] * self.beta[..., None]  # (M, j, n)
        E = Jn[k] * self.gamma[..., None] + Jt[k] * self.delta[..., None]  # (M, j, n)
        e = phi0[k] * self.gamma / h
        A = np.einsum("mjn,min->mji", E, C) + self.pad
        det = np.linalg.det(A)
        ok = np.abs(det) > 1e-12
        A[~ok] = np.eye(n)
        rhs = np.stack([-(e + E @ a), -(E @ b)], axis=-1) * self.used[..., None]  # (M, j, 2)
        f = np.linalg.solve(A, rhs)  # (M, j, 2): f0, f1 of each unknown
        va = a + np.einsum("mjn,mj->mn", C, f[..., 0])
        vb = b + np.einsum("mjn,mj->mn", C, f[..., 1])
        cn = np.einsum("mkj,mjs->mks", self.S_cn, f)  # (M, nc, 2)
        ft = np.einsum("mkj,mjs->mks", self.S_ft, f)
        s0, s1 = va @ Jt.T, vb @ Jt.T  # tangential speed (M, nc)
        mc = self.mu[None, :, None] * cn
        r0 = [cn[..., 0], self.cn_max - cn[..., 0], mc[..., 0] - ft[..., 0], mc[..., 0] + ft[..., 0],
              phi0 + h * va @ Jn.T, self.lam_max - s0, self.lam_max + s0, -self.slide * s0]
        r1 = [cn[..., 1], -cn[..., 1], mc[..., 1] - ft[..., 1], mc[..., 1] + ft[..., 1],
              h * vb @ Jn.T, -s1, s1, -self.slide * s1]
        if self.state_bounds:
            qa, qb = q + h * va, h * vb
            r0 += [self.v_max - va, self.v_max + va, self.q_hi - qa, qa - self.q_lo]
            r1 += [-vb, vb, -qb, qb]
        r0, r1 = np.concatenate(r0, axis=1), np.concatenate(r1, axis=1)
        slack = r0 + tol * (1.0 + np.abs(r0))
        up, dn = r1 > 1e-12, r1 < -1e-12
        flat_bad = (~(up | dn) & (slack < 0)).any(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -slack / r1
        lo = np.maximum(cm.u_lo[0], np.max(np.where(up, bound, -np.inf), axis=1))
        hi = np.minimum(cm.u_hi[0], np.min(np.where(dn, bound, np.inf), axis=1))
        feas = ok & ~flat_bad & (lo <= hi)
        if not feas.any():
            raise NoContactModeError(f"{cm.name}: no contact mode of the one-step problem is "
                                     f"feasible at x = {np.round(x, 4).tolist()}")
        xa = np.hstack([q + h * va, va]) - cm.x_star
        xb = np.hstack([h * vb, vb])
        us = float(cm.u_star[0])
        xaW, xbW = xa @ Wq, xb @ Wq
        al = np.einsum("mi,mi->m", xbW, xb) + R
        be = 2 * np.einsum("mi,mi->m", xaW, xb) + xb @ g - 2 * R * us
        ga = np.einsum("mi,mi->m", xaW, xa) + xa @ g + R * us * us
        u = np.clip(-be / (2 * al), lo, hi)
        cost = np.where(feas, al * u * u + be * u + ga, np.inf)
        m = int(np.argmin(cost))
        um = float(u[m])
        return StepSolution(np.array([um]), float(cost[m]), self.combos[m],
                            cn[m, :, 0] + cn[m, :, 1] * um, ft[m, :, 0] + ft[m, :, 1] * um,
                            xa[m] + cm.x_star + xb[m] * um)


def one_step_solver(cm: ContactModel, dt: float | None = None, method: str = "auto",
                    **miqp_options) -> OneStep | OneStepMIQP:
    """The one-step problem's solver for ``cm``: ``"enumeration"`` (:class:`OneStep`; one input,
    no joint-limit pairs), ``"miqp"`` (:class:`~.onestep.OneStepMIQP`, any model) or ``"auto"``
    (enumeration where it applies); the solver's ``method`` says which was chosen.
    ``miqp_options`` go to :class:`~.onestep.OneStepMIQP` (gap, time_limit, settings)."""
    if method not in ("auto", "enumeration", "miqp"):
        raise ValueError(f"one-step method must be auto, enumeration or miqp, not {method!r}")
    enumerable = cm.nu == 1 and cm.limited.size == 0
    if method == "enumeration" or (method == "auto" and enumerable):
        return OneStep(cm, dt)
    return OneStepMIQP(cm, dt, **miqp_options)


@dataclass
class OneStepController:
    """``u(x)`` of the one-step problem with weights ``Wq`` and a linear term from ``grad``
    (``None``: no linear term); records the latency of every tick in seconds."""

    step: OneStep | OneStepMIQP
    Wq: np.ndarray
    R: np.ndarray  # input weight (nu x nu)
    grad: NumpyMLP | None = None
    relax_state_bounds: bool = True  # if no mode fits the MIQP's velocity bounds, drop them
    limit_slack: float = 0.01  # m or rad past a joint limit a state is read as at the limit
    latency: list = field(default_factory=list)
    name: str = "one-step"

    def __call__(self, x) -> np.ndarray:
        t0 = time.perf_counter()
        x = self.step.cm.clamp_to_limits(x, self.limit_slack)
        g = np.zeros_like(x) if self.grad is None else self.grad.value_and_grad(x)[1]
        try:
            sol = self.step.solve(x, self.Wq, g, self.R)
        except NoContactModeError:
            if not (self.relax_state_bounds and getattr(self.step, "state_bounds", False)):
                raise
            self.step.state_bounds = False
            try:
                sol = self.step.solve(x, self.Wq, g, self.R)
            finally:
                self.step.state_bounds = True
        self.latency.append(time.perf_counter() - t0)
        return sol.u


def lvis_controller(cm: ContactModel, net: NumpyMLP, dt: float | None = None,
                    method: str = "auto", **miqp_options) -> OneStepController:
    """LVIS (thesis 5.3.4): one step with cost ``x1'Qx1 + u'Ru + grad J_hat(x0) . x1``;
    ``method`` and ``miqp_options`` as :func:`one_step_solver`."""
    return OneStepController(one_step_solver(cm, dt, method, **miqp_options), cm.Q,
                             np.asarray(cm.R, float), net, name="LVIS")


def mpc_lqr_controller(cm: ContactModel, lqr: LQR, dt: float | None = None,
                       method: str = "auto", **miqp_options) -> OneStepController:
    """MPC + LQR (thesis 5.4.1): one step with cost ``x1'Qx1 + u'Ru + x1'S x1``; ``method``
    and ``miqp_options`` as :func:`one_step_solver`."""
    return OneStepController(one_step_solver(cm, dt, method, **miqp_options), cm.Q + lqr.S,
                             np.asarray(cm.R, float), None, name="MPC + LQR")


@dataclass
class PolicyController:
    """The policy net (thesis 5.3.6): ``u = clip(net(x))``."""

    cm: ContactModel
    net: NumpyMLP
    latency: list = field(default_factory=list)
    name: str = "policy net"

    def __call__(self, x) -> np.ndarray:
        t0 = time.perf_counter()
        u = self.cm.clip_input(self.net(np.asarray(x, float)))
        self.latency.append(time.perf_counter() - t0)
        return u


@dataclass
class MIQPController:
    """The full N-step MIQP of eq. 5.4 solved at every tick (expensive reference); falls back to
    the LQR input when the solver returns no incumbent."""

    cm: ContactModel
    lqr: LQR
    backend: str = "scip"
    time_limit: float = 3.0
    gap: float = 0.01
    latency: list = field(default_factory=list)
    name: str = "N-step MIQP"

    def __call__(self, x) -> np.ndarray:
        from contactmip.mip import solve

        from .trajopt import build_trajopt
        t0 = time.perf_counter()
        to = build_trajopt(self.cm, x, lqr_ctrl=self.lqr)
        _, ws, _, _ = to.best_warm_start({"lqr": self.lqr})
        res = solve(to.model, self.backend, time_limit=self.time_limit, gap=self.gap,
                    warm_start=ws)
        u = self.lqr(x) if res.x is None else self.cm.clip_input(res.value(to.horizon.u)[0])
        self.latency.append(time.perf_counter() - t0)
        return u
