"""Discrete LQR baselines (thesis 5.3.2: the terminal cost x_N' S x_N is an LQR cost-to-go).

- Without contacts (cart-pole): linearise ``xdot = f(x, u)`` exactly about the nominal state
  (Pinocchio's ABA derivatives), discretise with a zero-order hold, solve the discrete Riccati
  equation.
- With contacts held (humanoid feet): the dynamics constrained by ``Jc vdot = 0``,
  ``vdot = (I - Jbar Jc) H^-1 (B u - n)``, ``Jbar = H^-1 Jc' (Jc H^-1 Jc')^-1``, linearised by
  central differences and restricted to the nullspace of ``[Jc 0; 0 Jc]`` before the Riccati
  solve (Mason et al. 2016, as in LCPSim.jl); the nominal input balances gravity with foot
  forces (minimum-norm solution).

Inputs whose effort limits are both zero (the humanoid's base) are left out of the design.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .errors import ContactError


@dataclass
class LQR:
    """``u = clip(u_star - K (x - x_star))`` to the effort limits; cost-to-go ``dx' S dx``."""

    K: np.ndarray
    S: np.ndarray
    x_star: np.ndarray
    u_star: np.ndarray
    dt: float
    A: np.ndarray  # the discrete model the gain was designed on (full state coordinates)
    B: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray

    def __call__(self, x) -> np.ndarray:
        u = self.u_star - self.K @ (np.asarray(x, dtype=float) - self.x_star)
        return np.clip(u, self.u_lo, self.u_hi)

    def cost_to_go(self, x) -> float:
        dx = np.asarray(x, dtype=float) - self.x_star
        return float(dx @ self.S @ dx)


def dlqr(A, B, Q, R) -> tuple[np.ndarray, np.ndarray]:
    """Gain ``K`` and cost-to-go ``S`` of ``x+ = A x + B u`` with cost ``sum x'Qx + u'Ru``."""
    S = sla.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A)
    return K, 0.5 * (S + S.T)


def zoh(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ``xdot = A x + B u``."""
    nx, nu = B.shape
    E = sla.expm(np.block([[A, B], [np.zeros((nu, nx + nu))]]) * dt)
    return E[:nx, :nx], E[:nx, nx:]


def linearize_continuous(model, x, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ``(A, B, xdot)`` of ``xdot = [v; H^-1 (B u - n(q, v))]`` at ``(x, u)``."""
    n = model.n
    x, u = np.asarray(x, float), np.asarray(u, float)
    a, da_dq, da_dv, da_dtau = model.robot.forward_dynamics_derivatives(x[:n], x[n:], model.B @ u)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [da_dq, da_dv]])
    B = np.vstack([np.zeros((n, model.nu)), da_dtau @ model.B])
    return A, B, np.concatenate([x[n:], a])


def _actuated(model) -> np.ndarray:
    return np.flatnonzero(~((model.u_lo == 0) & (model.u_hi == 0)))


def nominal_input(model, points) -> tuple[np.ndarray, np.ndarray]:
    """Input and point forces holding ``model.x_star`` static: min-norm solution of
    ``B u + Jc' f = n(q*, 0)`` over actuated inputs and in-plane forces (N)."""
    n, act = model.n, _actuated(model)
    q = model.x_star[:n]
    Jc = model.robot.point_jacobians(q, points).reshape(-1, n)
    g = model.robot.bias(q, np.zeros(n))
    sol = np.linalg.lstsq(np.hstack([model.B[:, act], Jc.T]), g, rcond=None)[0]
    u = np.zeros(model.nu)
    u[act] = sol[: act.size]
    f = sol[act.size:].reshape(len(points), 2)
    if not np.allclose(model.B @ u + Jc.T @ f.reshape(-1), g, atol=1e-8):
        raise ContactError(f"{model.name}: no input balances gravity with contacts {points}")
    return u, f


def constrained_linearization(model, points, u_star, eps: float = 1e-6):
    """Continuous ``(A, B)`` of the dynamics with ``points`` held fixed, by central differences,
    and the contact Jacobian at the nominal configuration.

    ``Jc`` is re-evaluated at every perturbed configuration: LCPSim.jl held it at the nominal
    one, which drops the first-order term ``d(Jc(q)' f)/dq`` of the weight-bearing foot forces;
    without it the gain lets the re-linearised plant drift to a joint limit after a small push.
    """
    n, r = model.n, model.robot
    Jc = r.point_jacobians(model.x_star[:n], points).reshape(-1, n)

    def projector(q):
        Jc = r.point_jacobians(q, points).reshape(-1, n)
        Hi = np.linalg.inv(r.mass_matrix(q))
        Jbar = Hi @ Jc.T @ np.linalg.inv(Jc @ Hi @ Jc.T)
        return (np.eye(n) - Jbar @ Jc) @ Hi

    def vdot(x):
        q, v = x[:n], x[n:]
        return projector(q) @ (model.B @ u_star - r.bias(q, v))

    x0 = model.x_star
    cols = [(vdot(x0 + eps * e) - vdot(x0 - eps * e)) / (2 * eps) for e in np.eye(2 * n)]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [np.array(cols).T]])
    B = np.vstack([np.zeros((n, model.nu)), projector(x0[:n]) @ model.B])
    return A, B, Jc


def lqr(model, dt: float | None = None, Q=None, R=None) -> LQR:
    """The model's LQR (see module doc); ``Q, R`` default to the model's cost weights."""
    dt = model.dt if dt is None else float(dt)
    Q = model.Q if Q is None else np.asarray(Q, float)
    R = model.R if R is None else np.asarray(R, float)
    act = _actuated(model)
    nx = model.nx
    if model.lqr_contacts:
        points = list(model.lqr_contacts)
        u_star, _ = nominal_input(model, points)
        A, B, Jc = constrained_linearization(model, points, u_star)
        Nsp = sla.null_space(sla.block_diag(Jc, Jc))
    else:
        u_star = model.u_star
        A, B, _ = linearize_continuous(model, model.x_star, u_star)
        Nsp = np.eye(nx)
    Ad, Bd = zoh(Nsp.T @ A @ Nsp, Nsp.T @ B[:, act], dt)
    Km, Sm = dlqr(Ad, Bd, Nsp.T @ Q @ Nsp, R[np.ix_(act, act)])
    K = np.zeros((model.nu, nx))
    K[act] = Km @ Nsp.T
    Afull, Bfull = zoh(A, B, dt)
    return LQR(K, Nsp @ Sm @ Nsp.T, model.x_star.copy(), u_star, dt, Afull, Bfull,
               model.u_lo, model.u_hi)
