"""The zero-step capture region of a standing robot (thesis 5.4.2, Fig. 5-12).

The thesis estimates, after Pratt et al. 2006 ("Capture Point: A Step toward Humanoid Push
Recovery", its ref. [88]), the initial velocities a controller can recover from without a step:
those whose instantaneous capture point (ICP) lies between the feet. The ICP of the linear
inverted pendulum (constant CoM height ``z``, ``omega = sqrt(g / z)``) is

    y_icp = y_c + ydot_eff / omega.

The body's spin is the flywheel the thesis mentions: stopping the centroidal angular momentum
``k`` by the ground force keeps the angular momentum about the ground point,
``k - m z ydot`` (vertical CoM velocity neglected, as the pendulum does), so the pendulum starts
with ``ydot_eff = ydot_c - k / (m z)`` (``k`` about the plane's normal ``e_h x e_v``).
Mass, CoM, its velocity and ``k`` are the model's own (Pinocchio's centroidal momentum).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from contactmip.errors import InputError


@dataclass(frozen=True)
class Capture:
    """The pendulum of one state: mass, CoM height, CoM horizontal position and velocity,
    centroidal angular momentum about the plane normal and inertia, and the support interval."""

    mass: float
    height: float
    com: float
    com_velocity: float
    momentum: float
    inertia: float
    support: tuple[float, float]
    gravity: float

    @property
    def omega(self) -> float:
        return float(np.sqrt(self.gravity / self.height))

    @property
    def point(self) -> float:
        """The instantaneous capture point (horizontal coordinate)."""
        v_eff = self.com_velocity - self.momentum / (self.mass * self.height)
        return self.com + v_eff / self.omega

    @property
    def captured(self) -> bool:
        lo, hi = self.support
        return bool(lo <= self.point <= hi)


def _feet(cm) -> tuple[str, ...]:
    if not cm.lqr_contacts:
        raise InputError(f"{cm.name}: the capture region needs the feet; the model file declares "
                         f"no lqr_contacts")
    return tuple(cm.lqr_contacts)


def capture(cm, x) -> Capture:
    """The capture pendulum of state ``x``; the support is the span of the model's feet
    (``lqr_contacts``) along the floor."""
    x = cm.check_state(x)
    feet = _feet(cm)
    r = cm.robot
    q, v = x[: cm.n], x[cm.n:]
    h_axis, v_axis = np.eye(3)[r.axes[0]], np.eye(3)[r.axes[1]]
    normal = np.cross(h_axis, v_axis)
    pin.ccrba(r.model, r.data, q, v)  # data.com[0], data.hg (about the CoM), data.Ig
    c = np.array(r.data.com[0])
    height = float(c @ v_axis)
    if height <= 0:
        raise InputError(f"{cm.name}: the CoM is not above the floor (height {height:.4g} m)")
    mass = float(r.data.Ig.mass)
    feet_h = r.point_positions(q, list(feet))[:, 0]
    return Capture(mass=mass, height=height, com=float(c @ h_axis),
                   com_velocity=float(r.data.hg.linear @ h_axis) / mass,
                   momentum=float(r.data.hg.angular @ normal),
                   inertia=float(normal @ r.data.Ig.inertia @ normal),
                   support=(float(feet_h.min()), float(feet_h.max())), gravity=r.gravity)


def capture_region(cm, lateral, angular, lateral_joint: int = 0,
                   angular_joint: int | None = None) -> np.ndarray:
    """Boolean mask ``[len(lateral), len(angular)]``: from the nominal state with the base's
    lateral velocity (``v[lateral_joint]``) and angular velocity (``v[angular_joint]``, the
    model's tilt joint by default) set, is the ICP between the feet (Fig. 5-12)."""
    angular_joint = cm.tilt if angular_joint is None else angular_joint
    if angular_joint is None:
        raise InputError(f"{cm.name}: no angular joint given and the model declares no tilt")
    for name, j in (("lateral_joint", lateral_joint), ("angular_joint", angular_joint)):
        if not (isinstance(j, (int, np.integer)) and 0 <= j < cm.n):
            raise InputError(f"{name} must be a joint index in [0, {cm.n}), not {j!r}")
    lateral = np.asarray(lateral, dtype=float).reshape(-1)
    angular = np.asarray(angular, dtype=float).reshape(-1)
    if not (np.isfinite(lateral).all() and np.isfinite(angular).all()):
        raise InputError("capture region: velocities must be finite")
    mask = np.zeros((lateral.size, angular.size), dtype=bool)
    for i, vl in enumerate(lateral):
        for j, va in enumerate(angular):
            x = np.array(cm.x_star, dtype=float)
            x[cm.n + lateral_joint] += vl
            x[cm.n + angular_joint] += va
            mask[i, j] = capture(cm, x).captured
    return mask


def humanoid_grid(points: int = 15) -> tuple[np.ndarray, np.ndarray]:
    """The evaluation grid's axes (5.4.2): base lateral velocity linspace(-1.5, 1.5) m/s and
    angular velocity linspace(-pi, pi) rad/s."""
    return np.linspace(-1.5, 1.5, points), np.linspace(-np.pi, np.pi, points)
