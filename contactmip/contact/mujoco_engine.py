"""An independent physics engine for the contact models: MuJoCo (Todorov, Erez and Tassa 2012).

The thesis evaluates its controllers in closed loop at 100 Hz (5.4.1, 5.4.2); this module runs
the same :class:`~.model.ContactModel` in MuJoCo's soft-contact dynamics instead of the LCP time
stepping the optimiser was trained on. :func:`mjcf` writes the model from the robot's Pinocchio
model (read from the same URDF): one MuJoCo body per link with mass, each carrying the chain of
massless links before it as extra joints (so the humanoid's planar base is two slide joints and a
hinge on the pelvis; MuJoCo has no planar joint and rejects massless moving bodies), the contact
points as sites and small spheres, the model's surfaces as planes, one explicit contact pair per
:class:`~.model.ContactPair` (no other geometry collides), the model's joint limits and one motor
per input with its effort limits. :class:`MujocoSimulator` steps it with our state ``[q, v]`` and
input ordering. MuJoCo is imported only when an engine is built.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from contactmip.errors import InputError

from .errors import EngineUnavailable, InvalidStateError, SimulationError, URDFError

INTEGRATORS = ("euler", "implicitfast", "implicit")  # RK4 re-evaluates contacts per stage
CONES = ("elliptic", "pyramidal")
# MuJoCo's divergence warnings; on any of them mj_step silently resets the state to qpos0
DIVERGED = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


def _mujoco():
    try:
        import mujoco
    except ImportError as err:
        raise EngineUnavailable(f"the MuJoCo engine needs the 'mujoco' package (pip install "
                                f"mujoco): {err}") from None
    return mujoco


@dataclass(frozen=True)
class MujocoOptions:
    """MuJoCo's integration and soft-contact parameters (MuJoCo documentation, "Computation").

    ``solref``/``solimp`` apply to every contact pair and joint limit. The default constraint
    is critically damped with a 5 ms time constant (MuJoCo's default is 20 ms, its floor two
    timesteps): half the evaluation's 10 ms controller period, so an impact is over within about
    one period, as the LCP simulator's one-step impulse is.
    """

    timestep: float = 1e-3  # s, MuJoCo step; the controller period is a whole number of them
    integrator: str = "implicitfast"  # one of INTEGRATORS (MuJoCo's recommended default)
    cone: str = "elliptic"  # friction cone, one of CONES; in the plane both are |f_t| <= mu f_n
    solref: tuple[float, float] = (0.005, 1.0)  # (time constant s, damping ratio) of constraints
    # impedance (dmin, dmax, width m, midpoint, power): 0.95 at contact, 0.99 from 1 mm deep
    solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    point_radius: float = 0.005  # m, contact spheres; planes sit this far back so gaps are ours
    limit_tol: float = 0.1  # m or rad a given state may pass a joint limit (limits are soft)

    def __post_init__(self):
        if not (np.isfinite(self.timestep) and self.timestep > 0):
            raise InputError(f"MuJoCo timestep must be positive and finite, got {self.timestep}")
        if self.integrator not in INTEGRATORS:
            raise InputError(f"MuJoCo integrator must be one of {INTEGRATORS}, "
                             f"not {self.integrator!r}")
        if self.cone not in CONES:
            raise InputError(f"MuJoCo friction cone must be one of {CONES}, not {self.cone!r}")
        ref, imp = np.asarray(self.solref, float), np.asarray(self.solimp, float)
        if ref.shape != (2,) or not np.isfinite(ref).all() or ref[1] <= 0:
            raise InputError(f"solref must be (time constant, damping ratio > 0), "
                             f"got {self.solref}")
        if ref[0] < 2 * self.timestep:  # MuJoCo would silently raise it to 2 timesteps
            raise InputError(f"solref time constant {ref[0]:g} s is below twice the timestep "
                             f"{self.timestep:g} s")
        if (imp.shape != (5,) or not np.isfinite(imp).all() or not 0 < imp[0] <= imp[1] < 1
                or imp[2] <= 0 or not 0 < imp[3] < 1 or imp[4] < 1):
            raise InputError(f"solimp must be (dmin <= dmax in (0, 1), width > 0, midpoint in "
                             f"(0, 1), power >= 1), got {self.solimp}")
        if not (np.isfinite(self.point_radius) and self.point_radius > 0):
            raise InputError(f"point_radius must be positive, got {self.point_radius}")
        if not (np.isfinite(self.limit_tol) and self.limit_tol >= 0):
            raise InputError(f"limit_tol must be non-negative, got {self.limit_tol}")


def _num(*values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _in_space(robot, v2) -> np.ndarray:
    """A vector of the plane of motion in world coordinates."""
    v = np.zeros(3)
    v[robot.axes] = v2
    return v


def _joint_kind(pm, i) -> tuple[str, np.ndarray]:
    """``("slide" | "hinge", axis)`` of a scalar Pinocchio joint, from its motion subspace."""
    jd = pm.joints[i].createData()
    pm.joints[i].calc(jd, np.zeros(pm.nq))
    S = np.array(jd.S).reshape(-1)
    lin, ang = S[:3], S[3:]
    if not lin.any() and ang.any():
        return "hinge", ang
    if lin.any() and not ang.any():
        return "slide", lin
    raise URDFError(f"joint {pm.names[i]!r} is neither prismatic nor revolute")


def _link_name(pm, i) -> str:
    """The URDF link attached at joint ``i``'s origin (the body frame whose parent is the joint)."""
    return next(f.name for f in pm.frames if f.type == pin.FrameType.BODY and f.parentJoint == i
                and pm.frames[f.parentFrame].type == pin.FrameType.JOINT)


def _placement(el, M) -> None:
    if M.translation.any():
        el.set("pos", _num(M.translation))
    if not np.array_equal(M.rotation, np.eye(3)):
        qt = pin.Quaternion(M.rotation)
        el.set("quat", _num(qt.w, qt.x, qt.y, qt.z))


def mjcf(model, options: MujocoOptions = MujocoOptions()) -> str:
    """MJCF text of ``model`` (a :class:`~.model.ContactModel`), see the module doc."""
    robot, pm, r = model.robot, model.robot.model, options.point_radius
    ref, imp = _num(options.solref), _num(options.solimp)
    root = ET.Element("mujoco", model=model.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="false")
    ET.SubElement(root, "option", timestep=repr(options.timestep), integrator=options.integrator,
                  cone=options.cone, gravity=_num(pm.gravity.linear))
    world = ET.SubElement(root, "worldbody")
    surfaces = {c.surface.name: c.surface for c in model.contacts}
    for s in surfaces.values():
        n = _in_space(robot, s.normal)
        ET.SubElement(world, "geom", name=s.name, type="plane", size="0 0 1", contype="0",
                      conaffinity="0", pos=_num(_in_space(robot, s.point) - r * n), zaxis=_num(n))

    children = [[] for _ in range(pm.njoints)]
    for i in range(1, pm.njoints):
        children[pm.parents[i]].append(i)
    points = {}  # joint -> contact-point frames on it
    for name, fid in robot.points.items():
        points.setdefault(pm.frames[fid].parentJoint, []).append(name)
    limited = {robot.joint_names[j] for j in model.limited}

    def body(parent, i):
        chain = [i]  # massless links with one child joint at their origin share the child's body
        while (pm.inertias[i].mass == 0 and len(children[i]) == 1 and i not in points
               and pm.jointPlacements[children[i][0]].isIdentity()):
            i = children[i][0]
            chain.append(i)
        inertia = pm.inertias[i]
        if inertia.mass <= 0:
            raise URDFError(f"{robot.path.name}: joint {pm.names[i]!r} moves a link without mass "
                            f"that cannot share a body with a massive child (MuJoCo needs mass)")
        el = ET.SubElement(parent, "body", name=_link_name(pm, i))
        _placement(el, pm.jointPlacements[chain[0]])
        I = inertia.inertia
        ET.SubElement(el, "inertial", pos=_num(inertia.lever), mass=repr(float(inertia.mass)),
                      fullinertia=_num(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))
        for j in chain:
            kind, axis = _joint_kind(pm, j)
            name = pm.names[j]
            jel = ET.SubElement(el, "joint", name=name, type=kind, axis=_num(axis))
            if name in limited:
                k = pm.idx_qs[j]
                jel.attrib.update(limited="true", solreflimit=ref, solimplimit=imp,
                                  range=_num(pm.lowerPositionLimit[k], pm.upperPositionLimit[k]))
        for p in points.get(i, []):
            M = pm.frames[robot.points[p]].placement
            site = ET.SubElement(el, "site", name=p, size=repr(r))
            _placement(site, M)
            geom = ET.SubElement(el, "geom", name=p, type="sphere", size=repr(r), contype="0",
                                 conaffinity="0")
            _placement(geom, M)
        for c in children[i]:
            body(el, c)

    for c in children[0]:
        body(world, c)

    contact = ET.SubElement(root, "contact")
    for c in model.contacts:
        mu = c.surface.mu
        ET.SubElement(contact, "pair", name=c.name, geom1=c.surface.name, geom2=c.point,
                      condim="3" if mu > 0 else "1", friction=_num(mu, mu, 0, 0, 0),
                      solref=ref, solimp=imp, margin="0", gap="0")
    actuator = ET.SubElement(root, "actuator")
    for k in _actuated_inputs(model):
        j = int(np.flatnonzero(model.B[:, k])[0])
        ET.SubElement(actuator, "motor", name=model.input_names[k], joint=robot.joint_names[j],
                      gear=repr(float(model.B[j, k])), ctrllimited="true",
                      ctrlrange=_num(model.u_lo[k], model.u_hi[k]))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def _actuated_inputs(model) -> np.ndarray:
    """Inputs with a non-empty effort range; each must drive exactly one joint."""
    act = np.flatnonzero(model.u_hi > model.u_lo)
    for k in range(model.nu):
        nz = np.flatnonzero(model.B[:, k])
        if k in act and nz.size != 1:
            raise URDFError(f"{model.name}: input {model.input_names[k]!r} drives {nz.size} "
                            f"joints; the MuJoCo writer maps each input to one joint")
        if k not in act and model.u_lo[k] != 0:
            raise URDFError(f"{model.name}: input {model.input_names[k]!r} has the empty "
                            f"effort range [{model.u_lo[k]:g}, {model.u_hi[k]:g}]; only [0, 0] "
                            f"is accepted")
    return act


@dataclass
class MujocoStep:
    """One controller period: next state and the mean contact force of each pair over it (N),
    along the surface normal and tangent (:attr:`~.robot.Surface.tangent`), on the robot."""

    x_next: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray


@dataclass
class MujocoTrajectory:
    """States ``x[0..T]``, inputs, and per step the mean normal / tangential pair forces (N)."""

    dt: float
    x: np.ndarray
    u: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    pair_names: list[str]

    def __len__(self) -> int:
        return self.u.shape[0]


class MujocoSimulator:
    """``step(x, u)`` and ``rollout(x0, controller, steps)`` of a :class:`~.model.ContactModel`
    in MuJoCo, with the controller period ``dt`` (default ``model.dt``) split into
    ``substeps = dt / options.timestep`` MuJoCo steps with the input held. ``xml`` is the MJCF
    text, ``mj_model`` / ``mj_data`` MuJoCo's own objects (for its viewer, say)."""

    def __init__(self, model, options: MujocoOptions = MujocoOptions(), dt: float | None = None):
        mj = self._mj = _mujoco()
        self.model, self.options = model, options
        self.dt = model.dt if dt is None else float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InvalidStateError(f"controller period must be positive and finite, got {self.dt}")
        self.substeps = int(round(self.dt / options.timestep))
        if self.substeps < 1 or abs(self.substeps * options.timestep - self.dt) > 1e-9 * self.dt:
            raise InvalidStateError(f"controller period {self.dt:g} s is not a whole number of "
                                    f"MuJoCo timesteps {options.timestep:g} s")
        self.xml = mjcf(model, options)
        self.mj_model = mj.MjModel.from_xml_string(self.xml)
        self.mj_data = mj.MjData(self.mj_model)
        m, robot = self.mj_model, model.robot
        ids = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name) for name in robot.joint_names]
        self._qadr = np.array([m.jnt_qposadr[i] for i in ids])
        self._vadr = np.array([m.jnt_dofadr[i] for i in ids])
        self._act = _actuated_inputs(model)
        self._sites = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, p) for p in robot.points]
        # (surface geom, point geom) -> pair index; MuJoCo puts the plane first (lowest geom
        # type) and reports the force on the second geom along the normal from the first
        self._pairs = {(mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, c.surface.name),
                        mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, c.point)): k
                       for k, c in enumerate(model.contacts)}
        self._normal = np.array([_in_space(robot, c.surface.normal) for c in model.contacts])
        self._tangent = np.array([_in_space(robot, c.surface.tangent) for c in model.contacts])
        self._diverged = [int(getattr(mj.mjtWarning, w)) for w in DIVERGED]
        self._check_mapping()

    def _set(self, x) -> None:
        n, d = self.model.n, self.mj_data
        self._mj.mj_resetData(self.mj_model, d)
        d.qpos[self._qadr], d.qvel[self._vadr] = x[:n], x[n:]

    def _check_mapping(self) -> None:
        """Point positions, mass matrix and bias forces equal Pinocchio's at the nominal state
        and at a perturbed one (coordinate order, signs, joint origins, inertias)."""
        mj, m, d, cm, robot = self._mj, self.mj_model, self.mj_data, self.model, self.model.robot
        n = cm.n
        wiggle = 0.1 * np.sin(1.0 + np.arange(2 * n))
        for x in (cm.x_star, cm.x_star + wiggle):
            q, v = x[:n], x[n:]
            self._set(x)
            mj.mj_forward(m, d)
            H = np.zeros((m.nv, m.nv))
            mj.mj_fullM(m, d, H)
            pin.framesForwardKinematics(robot.model, robot.data, q)
            pts = np.array([robot.data.oMf[f].translation for f in robot.points.values()])
            errs = {"contact points": np.abs(d.site_xpos[self._sites] - pts).max(initial=0.0),
                    "mass matrix": np.abs(H[np.ix_(self._vadr, self._vadr)]
                                          - robot.mass_matrix(q)).max(),
                    "bias forces": np.abs(d.qfrc_bias[self._vadr] - robot.bias(q, v)).max()}
            bad = {k: e for k, e in errs.items() if not e <= 1e-8}
            if bad:
                raise URDFError(f"{cm.name}: the MuJoCo model differs from the URDF's in "
                                f"{', '.join(f'{k} (by {e:.3g})' for k, e in bad.items())}")

    def check_state(self, x) -> np.ndarray:
        """``model.check_state`` with the joint limits widened by ``options.limit_tol``."""
        x = np.asarray(x, dtype=float).reshape(-1)
        cm, j = self.model, self.model.limited
        probe = x.copy()
        if x.size == cm.nx:  # a state slightly past a limit is checked at the limit
            lo, hi, tol = cm.q_lo[j], cm.q_hi[j], self.options.limit_tol
            near = (x[j] >= lo - tol) & (x[j] <= hi + tol)
            probe[j] = np.where(near, np.clip(x[j], lo, hi), x[j])
        cm.check_state(probe)
        return x

    def step(self, x, u, check_penetration: bool = True) -> MujocoStep:
        """One controller period from a checked state and input (the contact package's typed
        errors for wrong sizes, NaN, effort limits and, unless switched off, penetration); a
        step on which MuJoCo warns (it diverged, :data:`DIVERGED`, or ran out of room for
        contacts) is a SimulationError."""
        cm, mj, m, d = self.model, self._mj, self.mj_model, self.mj_data
        x, u = self.check_state(x), cm.check_input(u)
        if check_penetration:
            cm.check_penetration(x)
        self._set(x)
        d.ctrl[:] = u[self._act]
        force = np.zeros((len(cm.contacts), 3))
        f6 = np.zeros(6)
        said = []  # MuJoCo's warnings, instead of its printing them and writing MUJOCO_LOG.TXT
        before = mj.get_mju_user_warning()
        mj.set_mju_user_warning(said.append)
        try:
            for k in range(self.substeps):
                mj.mj_step(m, d)  # d.contact / efc_force: what acted during this step
                if any(w.number for w in d.warning):
                    diverged = any(d.warning[i].number for i in self._diverged)
                    raise SimulationError(
                        f"{cm.name}: MuJoCo {'diverged' if diverged else 'warned'} in timestep "
                        f"{k + 1} of {self.substeps} from the given state ({'; '.join(said)})"
                        + (f"; use a smaller timestep than {self.options.timestep:g} s"
                           if diverged else ""))
                for i in range(d.ncon):
                    con = d.contact[i]
                    mj.mj_contactForce(m, d, i, f6)
                    force[self._pairs[(con.geom1, con.geom2)]] += \
                        con.frame.reshape(3, 3).T @ f6[:3]
        finally:
            mj.set_mju_user_warning(before)
        force /= self.substeps
        x_next = np.concatenate([d.qpos[self._qadr], d.qvel[self._vadr]])
        return MujocoStep(x_next, np.einsum("ki,ki->k", force, self._normal),
                          np.einsum("ki,ki->k", force, self._tangent))

    def rollout(self, x0, controller=None, steps: int = 1) -> MujocoTrajectory:
        """Simulate ``steps`` periods with ``u = controller(x)`` (zero input when None);
        penetration is checked at the initial state only (soft contacts penetrate a little)."""
        cm, nc = self.model, len(self.model.contacts)
        x = self.check_state(x0)
        X, U = np.empty((steps + 1, cm.nx)), np.empty((steps, cm.nu))
        Fn, Ft = np.empty((steps, nc)), np.empty((steps, nc))
        X[0] = x
        for k in range(steps):
            u = np.zeros(cm.nu) if controller is None else controller(x)
            s = self.step(x, u, check_penetration=(k == 0))
            U[k], Fn[k], Ft[k] = u, s.normal, s.tangent
            x = X[k + 1] = s.x_next
        return MujocoTrajectory(self.dt, X, U, Fn, Ft, [c.name for c in cm.contacts])
