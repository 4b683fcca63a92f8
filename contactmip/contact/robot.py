"""A planar rigid-body mechanism read from a URDF through Pinocchio.

The URDF holds the mechanism; what the contact layer adds comes from the model file (see
``contact.spec``): the plane of motion (two world axes), the environment surfaces (half-planes
with a point, an outward normal and a friction coefficient) and the named contact points (a
frame of the URDF, optionally offset in it). All configuration coordinates are scalar joints
(prismatic or revolute), so ``q`` and ``v`` have the same size and ``qdot = v`` (thesis eq. 5.1b
with V = I).

Quantities are those of the manipulator equation ``H(q) vdot + n(q, v) = tau`` (thesis eq. 5.1a
with ``C = -n``): :meth:`Robot.mass_matrix`, :meth:`Robot.bias`, its derivatives
:meth:`Robot.bias_derivatives`, and planar point positions / Jacobians.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import URDFError

AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class Surface:
    """A half-plane of the environment: ``n . (p - point) >= 0`` is free space (2-D, in plane)."""

    name: str
    point: np.ndarray  # (2,)
    normal: np.ndarray  # (2,), unit
    mu: float

    @property
    def tangent(self) -> np.ndarray:
        """In-plane tangent, the normal turned by +90 degrees."""
        return np.array([-self.normal[1], self.normal[0]])


def urdf_path(name: str) -> Path:
    """Path of a URDF shipped in ``contactmip/data/urdf``."""
    path = Path(str(resources.files("contactmip") / "data" / "urdf" / name))
    if not path.is_file():
        raise URDFError(f"no URDF named {name!r} in contactmip/data/urdf")
    return path


def load_urdf(path: str | Path) -> pin.Model:
    """The Pinocchio model of a URDF of scalar joints (prismatic or revolute)."""
    path = Path(path)
    if not path.is_file():
        raise URDFError(f"URDF file {path} does not exist")
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as err:  # what Pinocchio raises for a malformed URDF
        raise URDFError(f"{path}: not a URDF Pinocchio can read ({err})") from None
    if model.nq != model.nv:
        raise URDFError(f"{path.name}: only scalar joints are supported (nq={model.nq}, "
                        f"nv={model.nv}); use prismatic/revolute joints")
    return model


class Robot:
    """Pinocchio model and data of a planar mechanism, its environment surfaces and contact
    points: ``plane`` names two world axes (``("x", "z")``), ``surfaces`` maps names to
    :class:`Surface`, ``points`` maps names to ``(frame, offset)``; a point named as its frame,
    without offset, is that frame, any other is added as a frame at ``offset`` (m, in ``frame``)."""

    def __init__(self, path: str | Path, plane, surfaces: dict, points: dict):
        self.path = Path(path)
        self.model = load_urdf(path)
        self.n = self.model.nv
        self.joint_names = list(self.model.names)[1:]  # one coordinate per joint, in q order
        self.axes = np.array([AXES[a] for a in plane])
        self.surfaces = dict(surfaces)
        self.points = {name: self._point(name, frame, offset)
                       for name, (frame, offset) in points.items()}
        self.data = self.model.createData()
        self.total_mass = float(sum(i.mass for i in self.model.inertias))
        self.gravity = float(np.linalg.norm(self.model.gravity.linear))

    def _point(self, name: str, frame: str, offset) -> int:
        if not self.model.existFrame(frame):
            raise URDFError(f"{self.path.name}: contact point {name!r}: {frame!r} is not a "
                            f"frame of the model")
        offset = np.asarray(offset, dtype=float)
        if name == frame and not offset.any():
            return self.model.getFrameId(frame)
        if self.model.existFrame(name):
            raise URDFError(f"{self.path.name}: contact point {name!r} is already a frame of "
                            f"the model; name the offset point differently")
        parent = self.model.frames[self.model.getFrameId(frame)]
        placement = parent.placement * pin.SE3(np.eye(3), offset)
        return self.model.addFrame(pin.Frame(name, parent.parentJoint, self.model.getFrameId(frame),
                                             placement, pin.FrameType.OP_FRAME))

    @property
    def weight(self) -> float:
        """Total weight m g: the scale of all force variables (as in the original)."""
        return self.total_mass * self.gravity

    def joint_index(self, name: str) -> int:
        if name not in self.joint_names:
            raise URDFError(f"{self.path.name}: no joint {name!r}; joints are {self.joint_names}")
        return self.joint_names.index(name)

    # -- dynamics -------------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q, v) -> np.ndarray:
        """``n(q, v)``: Coriolis, centrifugal and gravity terms."""
        return pin.nonLinearEffects(self.model, self.data, np.asarray(q, float), np.asarray(v, float)).copy()

    def bias_derivatives(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """``(dn/dq, dn/dv)`` from Pinocchio's analytical RNEA derivatives at zero acceleration."""
        dq, dv, _ = pin.computeRNEADerivatives(self.model, self.data, np.asarray(q, float),
                                               np.asarray(v, float), np.zeros(self.n))
        return np.array(dq), np.array(dv)

    def forward_dynamics_derivatives(self, q, v, tau):
        """Exact ``(vdot, d vdot/dq, d vdot/dv, d vdot/dtau)`` of ``H vdot + n = tau`` (ABA)."""
        q, v, tau = (np.asarray(a, float) for a in (q, v, tau))
        a = pin.aba(self.model, self.data, q, v, tau).copy()
        dq, dv, dtau = pin.computeABADerivatives(self.model, self.data, q, v, tau)
        return a, np.array(dq), np.array(dv), np.array(dtau)

    # -- kinematics -----------------------------------------------------------------------
    def point_positions(self, q, names) -> np.ndarray:
        """In-plane world positions (k, 2) of the named frames."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return np.array([self.data.oMf[self.model.getFrameId(n)].translation[self.axes] for n in names])

    def point_jacobians(self, q, names) -> np.ndarray:
        """In-plane linear Jacobians (k, 2, n) of the named frames, world-aligned."""
        q = np.asarray(q, float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.array([pin.getFrameJacobian(self.model, self.data, self.model.getFrameId(n), rf)[self.axes]
                         for n in names])

    def skeleton(self, q) -> np.ndarray:
        """Line segments (k, 2, 2) in the plane from each joint to its child joints and to the
        contact points it carries (for drawing); the massless chain of joints up to the first
        body with mass (a planar floating base) is not drawn."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        origin = [self.data.oMi[i].translation[self.axes] for i in range(self.model.njoints)]
        first = next(i for i in range(1, self.model.njoints) if self.model.inertias[i].mass > 0)
        segs = [(origin[self.model.parents[i]], origin[i]) for i in range(first + 1, self.model.njoints)]
        for fid in self.points.values():
            segs.append((origin[self.model.frames[fid].parentJoint],
                         self.data.oMf[fid].translation[self.axes]))
        return np.array(segs)

    def energy(self, q, v) -> float:
        """Kinetic plus gravitational potential energy (potential zero at the world origin)."""
        q, v = np.asarray(q, float), np.asarray(v, float)
        kinetic = 0.5 * v @ self.mass_matrix(q) @ v
        return float(kinetic + pin.computePotentialEnergy(self.model, self.data, q))
