"""Differential flatness of the quadrotor (thesis 3.1.1, 3.2.5; Mellinger & Kumar 2011): thrust,
attitude, body rates and angular accelerations from position (with its derivatives up to snap)
and yaw. Body rates need jerk and angular accelerations snap: a degree-3 trajectory has
piecewise-constant jerk, so its rates jump and its angular accelerations are impulses — why the
degree-5 min-snap re-solve exists.

World frame z up, gravity -g z_W. A 2-D trajectory is flown in the horizontal plane z = 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import UAVError
from .trajectory import PiecewisePolynomial


@dataclass(frozen=True)
class QuadrotorParams:
    """mass (kg) and gravity (m/s^2); 0.5 kg is about the Hummingbird of Mellinger & Kumar."""

    mass: float = 0.5
    gravity: float = 9.81


@dataclass
class FlatState:
    """Along a trajectory at times ``time``: thrust u1 (N), its first two derivatives, rotation
    R = [x_B y_B z_B] (T, 3, 3), roll-pitch-yaw (Z-Y-X), body rates (p, q, r) and their
    derivatives (T, 3), both in the body frame."""

    time: np.ndarray
    position: np.ndarray
    thrust: np.ndarray
    thrust_rate: np.ndarray
    thrust_accel: np.ndarray
    rotation: np.ndarray
    euler: np.ndarray
    body_rates: np.ndarray
    angular_acceleration: np.ndarray


def _lift(v: np.ndarray) -> np.ndarray:
    if v.shape[1] == 3:
        return v
    if v.shape[1] == 2:
        return np.hstack([v, np.zeros((v.shape[0], 1))])
    raise UAVError(f"flatness needs a 2-D or 3-D trajectory, got {v.shape[1]}-D")


def _yaw(yaw, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(yaw, PiecewisePolynomial):
        if yaw.dim != 1:
            raise UAVError(f"the yaw trajectory must be 1-D, got {yaw.dim}-D")
        return tuple(yaw(tau, k)[:, 0] for k in range(3))
    psi = float(yaw)
    return np.full(tau.size, psi), np.zeros(tau.size), np.zeros(tau.size)


def _dot(a, b):
    return np.einsum("ti,ti->t", a, b)


def flat_state(traj: PiecewisePolynomial, tau, yaw=0.0,
               params: QuadrotorParams = QuadrotorParams()) -> FlatState:
    """The quadrotor's state and inputs along ``traj`` at times ``tau`` (Mellinger & Kumar 2011,
    eqs. 5-8; r and its derivative from differentiating y_B . x_C = 0 exactly, rather than their
    approximation r = psi_dot z_W . z_B). ``yaw`` is a constant or a 1-D PiecewisePolynomial."""
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    x, v, a, j, s = (_lift(traj(tau, k)) for k in range(5))
    psi, dpsi, ddpsi = _yaw(yaw, tau)
    m, g = params.mass, params.gravity
    t_vec = a + np.array([0.0, 0.0, g])
    norm = np.linalg.norm(t_vec, axis=1)
    if (norm <= 1e-9).any():
        raise UAVError("free fall (a = -g z_W) somewhere on the trajectory: attitude undefined")
    u1 = m * norm
    zB = t_vec / norm[:, None]
    xC = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=1)
    yC = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=1)
    yB = np.cross(zB, xC)
    yB /= np.linalg.norm(yB, axis=1)[:, None]
    xB = np.cross(yB, zB)
    R = np.stack([xB, yB, zB], axis=2)
    du1 = m * _dot(zB, j)
    h_w = (m * j - du1[:, None] * zB) / u1[:, None]              # omega x z_B
    p, q = -_dot(h_w, yB), _dot(h_w, xB)
    r = (p * _dot(xC, zB) + dpsi * _dot(yB, yC)) / _dot(xC, xB)
    w = p[:, None] * xB + q[:, None] * yB + r[:, None] * zB       # world frame
    w_h = np.cross(w, h_w)
    ddu1 = m * _dot(zB, s) + u1 * _dot(h_w, h_w)
    h_a = (m * s - ddu1[:, None] * zB - 2 * du1[:, None] * h_w) / u1[:, None] - w_h   # alpha x z_B
    dp, dq = -_dot(h_a, yB), _dot(h_a, xB)
    w_xB, w_yB = np.cross(w, xB), np.cross(w, yB)
    dr = (dp * _dot(xC, zB) + p * (dpsi * _dot(yC, zB) + _dot(xC, h_w))
          - r * (dpsi * _dot(yC, xB) + _dot(xC, w_xB))
          + ddpsi * _dot(yB, yC) + dpsi * _dot(w_yB, yC)) / _dot(xC, xB)
    euler = np.stack([np.arctan2(R[:, 2, 1], R[:, 2, 2]), -np.arcsin(np.clip(R[:, 2, 0], -1, 1)),
                      np.arctan2(R[:, 1, 0], R[:, 0, 0])], axis=1)
    return FlatState(tau, x, u1, du1, ddu1, R, euler, np.stack([p, q, r], axis=1),
                     np.stack([dp, dq, dr], axis=1))
