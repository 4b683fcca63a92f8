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

FREE, STICK, SLIDE_POS, SLIDE_NEG = 0, 1, 2, 3


@dataclass
class _Mode:
    active: np.ndarray  # contacts with zero gap
    stick: np.ndarray  # of those, sticking ones
    sign: np.ndarray  # friction = sign * mu * cn per active contact (0 when sticking)
    free: np.ndarray


@dataclass
class StepSolution:
    u: np.ndarray
    cost: float
    mode: tuple[int, ...]
    cn: np.ndarray  # normal forces per contact (units of total weight)
    ft: np.ndarray  # tangential friction forces per contact (same units)
    x1: np.ndarray


class OneStep:
    """The one-step contact MIQP of a model with one input, solved by its contact modes."""

    def __init__(self, cm: ContactModel, dt: float | None = None, state_bounds: bool = True,
                 tol: float = 1e-9):
        if cm.nu != 1:
            raise NoContactModeError(f"{cm.name}: mode enumeration is written for one input, "
                                     f"the model has {cm.nu}; use MIQPController")
        if cm.limited.size:
            raise NoContactModeError(f"{cm.name}: joint-limit pairs are not enumerated")
        self.cm, self.h = cm, float(cm.dt if dt is None else dt)
        self.state_bounds, self.tol = state_bounds, tol
        r = cm.robot
        self.points = [c.point for c in cm.contacts]
        self.nrm = np.array([c.surface.normal for c in cm.contacts])
        self.tan = np.array([c.surface.tangent for c in cm.contacts])
        self.spt = np.array([c.surface.point for c in cm.contacts])
        self.mu = np.array([c.surface.mu for c in cm.contacts])
        self.W = r.weight
        self.cn_max, self.lam_max = cm.forces.normal, cm.forces.speed
        self.B = cm.B[:, 0]
        n = cm.n
        self.n = n
        self.modes = []
        for combo in itertools.product((FREE, STICK, SLIDE_POS, SLIDE_NEG), repeat=len(self.points)):
            c = np.array(combo)
            act = np.flatnonzero(c != FREE)
            if act.size > n:  # more zero gaps than velocities: generically no solution
                continue
            self.modes.append((combo, _Mode(act, np.flatnonzero(c == STICK),
                                            np.select([c == SLIDE_POS, c == SLIDE_NEG], [1.0, -1.0])[act],
                                            np.flatnonzero(c == FREE))))
        # velocity and position bounds as the horizon has them (contact.horizon)
        self.v_max = cm.v_max
        self.q_lo, self.q_hi = cm.q_lo, cm.q_hi

    def affine_step(self, x):
        """Next velocity ``v+ = a + b u + Pn cn + Pt ft`` of eq. 5.1 at the linearisation point
        ``x`` (where the bias derivatives drop out), and the gap data ``phi0, Jn, Jt``."""
        r, h, n = self.cm.robot, self.h, self.n
        q, v = x[:n], x[n:]
        H = r.mass_matrix(q)
        Hinv = np.linalg.inv(H)
        J = r.point_jacobians(q, self.points)
        p = r.point_positions(q, self.points)
        Jn = np.einsum("ki,kin->kn", self.nrm, J)
        Jt = np.einsum("ki,kin->kn", self.tan, J)
        phi0 = np.einsum("ki,ki->k", p - self.spt, self.nrm)
        a = v - h * Hinv @ r.bias(q, v)
        b = h * Hinv @ self.B
        Pn = h * self.W * Hinv @ Jn.T
        Pt = h * self.W * Hinv @ Jt.T
        return a, b, Pn, Pt, phi0, Jn, Jt

    def solve(self, x, Wq: np.ndarray, g: np.ndarray, R: float) -> StepSolution:
        """Minimise ``dx1' Wq dx1 + g' dx1 + R du^2`` over one step from ``x`` (module doc)."""
        x = np.asarray(x, float)
        cm, h, n, tol = self.cm, self.h, self.n, self.tol
        a, b, Pn, Pt, phi0, Jn, Jt = self.affine_step(x)
        q = x[:n]
        xs, us = cm.x_star, float(cm.u_star[0])
        best = None
        for combo, m in self.modes:
            k = m.active
            cols = Pn[:, k] + Pt[:, k] * (m.sign * self.mu[k])
            C = np.hstack([cols, Pt[:, m.stick]])  # unknowns: cn of active, ft of sticking
            E = np.vstack([Jn[k], Jt[m.stick]])  # zero gap rows, zero slip rows
            e = np.concatenate([phi0[k] / h, np.zeros(m.stick.size)])  # gap = phi0 + h Jn v+
            if C.shape[1]:
                A = E @ C
                if abs(np.linalg.det(A)) < 1e-12:
                    continue
                Ai = np.linalg.inv(A)
                f0, f1 = -Ai @ (e + E @ a), -Ai @ (E @ b)
                va, vb = a + C @ f0, b + C @ f1
            else:
                f0 = f1 = np.zeros(0)
                va, vb = a, b
            rows0, rows1 = [], []
            na = k.size
            cn0, cn1 = f0[:na], f1[:na]
            rows0 += [cn0, self.cn_max - cn0]
            rows1 += [cn1, -cn1]
            if m.stick.size:
                pos = np.searchsorted(k, m.stick)
                ft0, ft1 = f0[na:], f1[na:]
                mc0, mc1 = self.mu[m.stick] * cn0[pos], self.mu[m.stick] * cn1[pos]
                rows0 += [mc0 - ft0, mc0 + ft0]
                rows1 += [mc1 - ft1, mc1 + ft1]
            sl = m.sign != 0
            if sl.any():  # sliding: speed against the friction, multiplier lam = |s| <= lam_max
                ks = k[sl]
                s0, s1 = -m.sign[sl] * (Jt[ks] @ va), -m.sign[sl] * (Jt[ks] @ vb)
                rows0 += [s0, self.lam_max - s0]
                rows1 += [s1, -s1]
            if m.free.size:  # free: gap open, some lam >= |s| within its bound
                kf = m.free
                rows0 += [phi0[kf] + h * Jn[kf] @ va, self.lam_max - Jt[kf] @ va,
                          self.lam_max + Jt[kf] @ va]
                rows1 += [h * Jn[kf] @ vb, -Jt[kf] @ vb, Jt[kf] @ vb]
            if self.state_bounds:
                qa, qb = q + h * va, h * vb
                rows0 += [self.v_max - va, self.v_max + va, self.q_hi - qa, qa - self.q_lo]
                rows1 += [-vb, vb, -qb, qb]
            r0, r1 = np.concatenate(rows0), np.concatenate(rows1)
            lo, hi = float(cm.u_lo[0]), float(cm.u_hi[0])
            scale = 1.0 + np.abs(r0)
            up, dn = r1 > 1e-14, r1 < -1e-14
            flat = ~(up | dn)
            if (r0[flat] < -tol * scale[flat]).any():
                continue
            if up.any():
                lo = max(lo, float(np.max(-(r0[up] + tol * scale[up]) / r1[up])))
            if dn.any():
                hi = min(hi, float(np.min(-(r0[dn] + tol * scale[dn]) / r1[dn])))
            if lo > hi:
                continue
            xa = np.concatenate([q + h * va, va]) - xs
            xb = np.concatenate([h * vb, vb])
            alpha = xb @ Wq @ xb + R
            beta = 2 * xa @ Wq @ xb + g @ xb - 2 * R * us
            u = min(max(-beta / (2 * alpha), lo), hi)
            cost = float(alpha * u * u + beta * u + xa @ Wq @ xa + g @ xa + R * us * us)
            if best is None or cost < best[0]:
                best = (cost, u, combo, k, m, f0 + f1 * u, xa + xs + xb * u)
        if best is None:
            raise NoContactModeError(f"{cm.name}: no contact mode of the one-step problem is "
                                     f"feasible at x = {np.round(x, 4).tolist()}")
        cost, u, combo, k, m, f, x1 = best
        cn, ft = np.zeros(len(self.points)), np.zeros(len(self.points))
        cn[k] = f[:k.size]
        ft[k] = m.sign * self.mu[k] * cn[k]
        ft[m.stick] = f[k.size:]
        return StepSolution(np.array([u]), cost, combo, cn, ft, x1)


@dataclass
class OneStepController:
    """``u(x)`` of the one-step problem with weights ``Wq`` and a linear term from ``grad``
    (``None``: no linear term); records the latency of every tick in seconds."""

    step: OneStep
    Wq: np.ndarray
    R: float
    grad: NumpyMLP | None = None
    relax_state_bounds: bool = True  # if no mode fits the MIQP's velocity bounds, drop them
    latency: list = field(default_factory=list)
    name: str = "one-step"

    def __call__(self, x) -> np.ndarray:
        t0 = time.perf_counter()
        x = np.asarray(x, float)
        g = np.zeros_like(x) if self.grad is None else self.grad.value_and_grad(x)[1]
        try:
            sol = self.step.solve(x, self.Wq, g, self.R)
        except NoContactModeError:
            if not (self.relax_state_bounds and self.step.state_bounds):
                raise
            self.step.state_bounds = False
            try:
                sol = self.step.solve(x, self.Wq, g, self.R)
            finally:
                self.step.state_bounds = True
        self.latency.append(time.perf_counter() - t0)
        return sol.u


def lvis_controller(cm: ContactModel, net: NumpyMLP, dt: float | None = None) -> OneStepController:
    """LVIS (thesis 5.3.4): one step with cost ``x1'Qx1 + u'Ru + grad J_hat(x0) . x1``."""
    return OneStepController(OneStep(cm, dt), cm.Q, float(cm.R[0, 0]), net, name="LVIS")


def mpc_lqr_controller(cm: ContactModel, lqr: LQR, dt: float | None = None) -> OneStepController:
    """MPC + LQR (thesis 5.4.1): one step with cost ``x1'Qx1 + u'Ru + x1'S x1``."""
    return OneStepController(OneStep(cm, dt), cm.Q + lqr.S, float(cm.R[0, 0]), None,
                             name="MPC + LQR")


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
