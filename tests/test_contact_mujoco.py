"""The MuJoCo engine against the URDFs, Pinocchio and the LCP simulator (issue 24).

Each test checks one fact by an independent route: masses and limits against the URDF text,
kinematics and dynamics against Pinocchio, falls and wall contacts against the LCP simulator
(rigid, one step per controller period) at the evaluation's controller period of 0.01 s.
"""
import subprocess
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from contactmip.contact import (CartPoleConfig, InputLimitError, InvalidStateError,
                                PenetrationError, Simulator, StateBoundsError, cartpole, humanoid)
from contactmip.contact.lqr import nominal_input
from contactmip.contact.mujoco_engine import (EngineUnavailable, MujocoOptions, MujocoSimulator,
                                              mjcf)
from contactmip.errors import ContactMipError, InputError

DT = 0.01  # s, the evaluation's controller period (thesis 5.4.1, 5.4.2: 100 Hz)


@pytest.fixture(scope="module")
def cp():
    return cartpole()


@pytest.fixture(scope="module")
def hm():
    return humanoid()


@pytest.fixture(scope="module")
def engines(cp, hm):
    return {"cartpole": MujocoSimulator(cp, dt=DT), "humanoid": MujocoSimulator(hm, dt=DT)}


def _id(m, kind, name):
    i = mujoco.mj_name2id(m, kind, name)
    assert i >= 0, f"no MuJoCo {kind} named {name!r}"
    return i


def put(sim, x):
    """Write our state into MuJoCo by joint name (not through the simulator's own mapping)."""
    m, d, robot = sim.mj_model, sim.mj_data, sim.model.robot
    mujoco.mj_resetData(m, d)
    for k, name in enumerate(robot.joint_names):
        j = _id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        d.qpos[m.jnt_qposadr[j]], d.qvel[m.jnt_dofadr[j]] = x[k], x[robot.n + k]
    mujoco.mj_forward(m, d)


def dofs(sim):
    m = sim.mj_model
    return [m.jnt_dofadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in sim.model.robot.joint_names]


def random_states(cm, count, rng, spread=1.0):
    """States with every limited joint inside its limits, all within ``spread`` of nominal."""
    lo = np.where(np.isin(np.arange(cm.n), cm.limited), cm.q_lo, -np.pi)
    hi = np.where(np.isin(np.arange(cm.n), cm.limited), cm.q_hi, np.pi)
    lo, hi = np.maximum(lo, cm.x_star[: cm.n] - spread), np.minimum(hi, cm.x_star[: cm.n] + spread)
    return [np.concatenate([rng.uniform(lo, hi), rng.uniform(-3, 3, cm.n)]) for _ in range(count)]


# -- 1. the MJCF model is the URDF's model --------------------------------------------------
@pytest.mark.parametrize("name", ["cartpole", "humanoid"])
def test_masses_and_limits_are_the_urdf_text(engines, name):
    sim = engines[name]
    m, cm = sim.mj_model, sim.model
    root = ET.parse(cm.robot.path).getroot()
    masses = {link.get("name"): float(link.find("inertial/mass").get("value"))
              for link in root.findall("link") if link.find("inertial") is not None}
    assert mujoco.mj_getTotalmass(m) == pytest.approx(sum(masses.values()), abs=1e-12)
    bodies = {m.body(i).name: m.body_mass[i] for i in range(1, m.nbody)}
    assert bodies == pytest.approx(masses, abs=1e-12)  # one body per link with mass, no other
    limits = {j.get("name"): j.find("limit") for j in root.findall("joint")
              if j.get("type") != "fixed"}
    limited = {cm.robot.joint_names[k] for k in cm.limited}
    for jname, lim in limits.items():
        j = m.joint(jname)
        assert bool(j.limited[0]) == (jname in limited)
        if jname in limited:
            urdf = [float(lim.get("lower")), float(lim.get("upper"))]
            assert j.range == pytest.approx(urdf, abs=1e-12)
        effort = float(lim.get("effort"))
        motors = [a for a in range(m.nu) if m.actuator_trnid[a, 0] == j.id]
        if effort > 0:  # one motor per actuated joint, within the URDF's effort limit
            assert len(motors) == 1
            assert m.actuator_ctrlrange[motors[0]] == pytest.approx([-effort, effort], abs=1e-12)
        else:
            assert motors == []


@pytest.mark.parametrize("name", ["cartpole", "humanoid"])
def test_contact_points_and_dynamics_equal_pinocchio(engines, name):
    """Sites at the contact frames, mass matrix and bias forces, nominal pose and 30 random states
    (a sign or origin error in the coordinate mapping would show at the random ones)."""
    sim = engines[name]
    cm, robot, m, d = sim.model, sim.model.robot, sim.mj_model, sim.mj_data
    v_idx = dofs(sim)
    for x in [cm.x_star] + random_states(cm, 30, np.random.default_rng(1)):
        q, v = x[: cm.n], x[cm.n:]
        put(sim, x)
        sites = np.array([d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE, p)] for p in robot.points])
        ours = robot.point_positions(q, list(robot.points))
        assert sites[:, robot.axes] == pytest.approx(ours, abs=1e-9)
        off_plane = np.setdiff1d(np.arange(3), robot.axes)
        assert np.abs(sites[:, off_plane]).max() < 1e-12
        H = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, H)
        assert H[np.ix_(v_idx, v_idx)] == pytest.approx(robot.mass_matrix(q), abs=1e-9)
        assert d.qfrc_bias[v_idx] == pytest.approx(robot.bias(q, v), abs=1e-9)


@pytest.mark.parametrize("name", ["cartpole", "humanoid"])
def test_mujoco_contact_distance_is_our_gap(engines, name):
    """At random states, the pairs MuJoCo finds in contact are those with a negative gap, and
    its distance equals our gap (the planes sit one sphere radius behind the surfaces)."""
    sim = engines[name]
    cm, m, d = sim.model, sim.mj_model, sim.mj_data
    geom = {(_id(m, mujoco.mjtObj.mjOBJ_GEOM, c.surface.name),
             _id(m, mujoco.mjtObj.mjOBJ_GEOM, c.point)): k for k, c in enumerate(cm.contacts)}
    found = 0
    for x in random_states(cm, 200, np.random.default_rng(2), spread=2.0):
        put(sim, x)
        gaps = cm.gaps(x)
        dist = {}
        for i in range(d.ncon):
            c = d.contact[i]
            dist[geom.get((c.geom1, c.geom2), geom.get((c.geom2, c.geom1)))] = c.dist
        assert set(dist) == set(np.flatnonzero(gaps < 0))
        for k, dk in dist.items():
            assert dk == pytest.approx(gaps[k], abs=1e-9)
        found += len(dist)
    assert found >= 20  # the sample does reach the surfaces


# -- 2. no contact change: the fall ----------------------------------------------------------
def crossing(traj_x, col, level=0.3):
    k = int(np.argmax(np.abs(traj_x[:, col]) >= level))
    assert k > 0, "never crossed"
    return k


@pytest.mark.parametrize("tilt", [0.05, -0.05])
def test_cartpole_falls_the_same_way_at_the_same_time(cp, engines, tilt):
    """Pole released at rest from a small tilt with zero input, no wall reached: |theta| reaches
    0.3 rad in the same direction within max(2 steps, 5 %); the cart recoils the same way."""
    x0 = np.array([0.0, tilt, 0.0, 0.0])
    mj = engines["cartpole"].rollout(x0, None, 80)
    lcp = Simulator(cp, dt=DT, relinearize=True).rollout(x0, None, 80)
    km, kl = crossing(mj.x, 1), crossing(lcp.x, 1)
    assert abs(km - kl) <= max(2, 0.05 * kl)
    assert np.sign(mj.x[km, 1]) == np.sign(lcp.x[kl, 1]) == np.sign(tilt)
    assert np.sign(mj.x[km, 0]) == np.sign(lcp.x[kl, 0]) == -np.sign(tilt)
    assert mj.normal[:km].max() == 0 and lcp.normal_forces()[:kl].max() == 0


@pytest.mark.parametrize("spin", [1.0, -1.0])
def test_humanoid_tips_over_the_same_way_at_the_same_time(hm, engines, spin):
    """Standing on both feet with the input that holds the nominal pose, pushed to rotate at
    +-1 rad/s: both feet stay loaded (> 1 N) until |theta| reaches 0.3 rad, in the same direction
    within max(2 steps, 5 %)."""
    u, _ = nominal_input(hm, ["l_foot", "r_foot"])
    x0 = hm.x_star.copy()
    x0[hm.n + 2] = spin
    mj = engines["humanoid"].rollout(x0, lambda x: u, 80)
    lcp = Simulator(hm, dt=DT, relinearize=True).rollout(x0, lambda x: u, 80)
    km, kl = crossing(mj.x, 2), crossing(lcp.x, 2)
    assert abs(km - kl) <= max(2, 0.05 * kl)
    assert np.sign(mj.x[km, 2]) == np.sign(lcp.x[kl, 2]) == np.sign(spin)
    feet = [k for k, c in enumerate(hm.contacts) if c.surface.name == "floor"]
    assert mj.normal[:km, feet].min() > 1.0 and lcp.normal_forces()[:kl, feet].min() > 1.0


# -- 3. with contact ------------------------------------------------------------------------
def first_force(forces, threshold=1.0):
    k = int(np.argmax(forces > threshold))
    assert forces[k] > threshold, "no contact force"
    return k


def test_cartpole_hits_the_wall_at_the_same_step(cp, engines):
    """Cart thrown at the right wall (4 m/s, pole tipping at 1 rad/s, zero input): the right-wall
    force (> 1 N) starts at the same step +-1, its impulse over the next 10 steps agrees within
    50 % (MuJoCo's is larger by about its restitution, 1 + e with e about 0.2: 3.9 against
    3.2 N s), the left wall is never touched; before the impact positions agree within 0.01
    (m, rad) and velocities within 0.1 (m/s, rad/s); the tip never sinks 5 mm into the wall, and
    the impact turns the pole back (thetadot < 0 two steps later) in both. After that they part:
    MuJoCo's tip rebounds (soft contact), the LCP's stays on the wall (inelastic impact)."""
    x0 = np.array([0.0, 0.0, 4.0, 1.0])
    mj = engines["cartpole"].rollout(x0, None, 45)
    lcp = Simulator(cp, dt=DT, relinearize=True).rollout(x0, None, 45)
    fm, fl = mj.normal, lcp.normal_forces()
    km, kl = first_force(fm[:, 1]), first_force(fl[:, 1])
    assert abs(km - kl) <= 1
    assert fm[:, 0].max() == 0 and fl[:, 0].max() == 0
    im, il = DT * fm[km: km + 10, 1].sum(), DT * fl[kl: kl + 10, 1].sum()
    assert 1 / 1.5 <= im / il <= 1.5
    k = min(km, kl)
    assert np.abs(mj.x[:k + 1, :2] - lcp.x[:k + 1, :2]).max() <= 0.01
    assert np.abs(mj.x[:k + 1, 2:] - lcp.x[:k + 1, 2:]).max() <= 0.1
    for traj in (mj, lcp):
        assert min(cp.gaps(x)[1] for x in traj.x) >= -5e-3
    assert mj.x[km + 2, 3] < 0 and lcp.x[kl + 2, 3] < 0


def test_humanoid_stands_on_its_weight(hm, engines):
    """Holding the nominal pose on the floor for 0.3 s: each foot carries half the weight from
    the URDF masses (total mass x g) within 2 % at every step, in both simulators."""
    u, _ = nominal_input(hm, ["l_foot", "r_foot"])
    root = ET.parse(hm.robot.path).getroot()
    weight = 9.81 * sum(float(e.get("value")) for e in root.iter("mass"))
    feet = [k for k, c in enumerate(hm.contacts) if c.surface.name == "floor"]
    mj = engines["humanoid"].rollout(hm.x_star, lambda x: u, 30)
    lcp = Simulator(hm, dt=DT, relinearize=True).rollout(hm.x_star, lambda x: u, 30)
    for forces in (mj.normal, lcp.normal_forces()):
        assert forces[:, feet] == pytest.approx(np.full((30, 2), weight / 2), rel=0.02)
        assert np.delete(forces, feet, axis=1).max() == 0
    assert np.abs(mj.x[:, : hm.n] - hm.x_star[: hm.n]).max() <= 1e-3  # soft feet sink < 1 mm


def test_humanoid_hand_reaches_the_wall_at_the_same_step(hm, engines):
    """Standing 0.16 m from the wall (left hand's gap) and pushed toward it at 1 m/s with the
    nominal input held: the hand-wall force (> 1 N) starts at the same step +-1, its impulse over
    the next 10 steps agrees within 35 %; before it, positions agree within 0.01 (m, rad) and
    velocities within 0.25 (m/s, rad/s)."""
    u, _ = nominal_input(hm, ["l_foot", "r_foot"])
    x0 = hm.x_star.copy()
    x0[0], x0[hm.n] = 0.4, 1.0
    hand = [c.name for c in hm.contacts].index("l_hand-wall")
    mj = engines["humanoid"].rollout(x0, lambda x: u, 30)
    lcp = Simulator(hm, dt=DT, relinearize=True).rollout(x0, lambda x: u, 30)
    fm, fl = mj.normal[:, hand], lcp.normal_forces()[:, hand]
    km, kl = first_force(fm), first_force(fl)
    assert abs(km - kl) <= 1
    im, il = DT * fm[km: km + 10].sum(), DT * fl[kl: kl + 10].sum()
    assert 1 / 1.35 <= im / il <= 1.35
    k, n = min(km, kl), hm.n
    assert np.abs(mj.x[:k + 1, :n] - lcp.x[:k + 1, :n]).max() <= 0.01
    assert np.abs(mj.x[:k + 1, n:] - lcp.x[:k + 1, n:]).max() <= 0.25



def test_reported_forces_are_the_momentum_change(hm, engines):
    """The reported pair forces (normal and tangential, N) account for the change of the
    humanoid's linear momentum ``(H v)`` of its base slides (Pinocchio) at every step of the push
    to the wall, with gravity, to 1e-3 N s against impulses up to 0.17 N s (MuJoCo integrates
    at its 1 ms timestep within each step)."""
    u, _ = nominal_input(hm, ["l_foot", "r_foot"])
    x0 = hm.x_star.copy()
    x0[0], x0[hm.n] = 0.4, 1.0
    mj = engines["humanoid"].rollout(x0, lambda x: u, 30)
    n, base = hm.n, [hm.robot.joint_index("base_y"), hm.robot.joint_index("base_z")]
    momentum = np.array([(hm.robot.mass_matrix(x[:n]) @ x[n:])[base] for x in mj.x])
    normals = np.array([c.surface.normal for c in hm.contacts])
    tangents = np.array([c.surface.tangent for c in hm.contacts])
    impulse = DT * (mj.normal @ normals + mj.tangent @ tangents + [0.0, -hm.robot.weight])
    assert np.abs(np.diff(momentum, axis=0) - impulse).max() <= 1e-3
    assert np.abs(DT * mj.tangent).max() > 0.05 and np.abs(DT * mj.normal[:, 0]).max() > 0.01


def test_frictionless_walls_push_only_along_their_normal():
    """The frictionless variant (mu = 0, one normal pair per wall) gets MuJoCo's frictionless
    contact: the wall still stops the pole, with no tangential force."""
    cm = cartpole(CartPoleConfig.frictionless())
    mj = MujocoSimulator(cm, dt=DT).rollout(np.array([0.0, 0.0, 4.0, 1.0]), None, 35)
    assert DT * mj.normal[:, 1].sum() > 1.0
    assert np.abs(mj.tangent).max() <= 1e-9

# -- 4. bad input ---------------------------------------------------------------------------
def test_bad_states_and_inputs_get_the_contact_errors(cp, hm, engines):
    sim, hsim = engines["cartpole"], engines["humanoid"]
    x, u = np.zeros(4), np.zeros(1)
    with pytest.raises(InvalidStateError, match="state has 3 entries"):
        sim.step(np.zeros(3), u)
    with pytest.raises(InvalidStateError, match="input has 2 entries"):
        sim.step(x, np.zeros(2))
    with pytest.raises(InvalidStateError, match="not finite"):
        sim.step(np.array([0.0, np.nan, 0.0, 0.0]), u)
    with pytest.raises(InvalidStateError, match="not finite"):
        sim.step(x, np.array([np.inf]))
    with pytest.raises(InputLimitError, match="cart force"):
        sim.step(x, np.array([25.0]))
    deep = np.array([1.45, 0.2, 0.0, 0.0])
    with pytest.raises(PenetrationError, match="pole_tip-right_wall"):
        sim.step(deep, u)
    assert np.isfinite(sim.step(deep, u, check_penetration=False).x_next).all()
    xh = hm.x_star.copy()
    j = hm.robot.joint_index("l_leg_extension")
    xh[j] = hm.q_hi[j] + 0.5 * hsim.options.limit_tol  # past a soft limit, as MuJoCo's own states
    assert np.isfinite(hsim.step(xh, hm.u_star, check_penetration=False).x_next).all()
    xh[j] = hm.q_hi[j] + 2 * hsim.options.limit_tol
    with pytest.raises(StateBoundsError, match="l_leg_extension"):
        hsim.step(xh, hm.u_star, check_penetration=False)
    with pytest.raises(InputLimitError, match="base_theta"):  # the base has no actuator
        hsim.step(hm.x_star, np.eye(hm.nu)[2])
    for err in (InvalidStateError, InputLimitError, PenetrationError, StateBoundsError):
        assert issubclass(err, ContactMipError) and issubclass(err, ValueError)


@pytest.mark.parametrize("kw, match", [
    ({"timestep": -1e-3}, "timestep"), ({"integrator": "rk4"}, "integrator"),
    ({"cone": "round"}, "cone"), ({"solref": (0.001, 1.0)}, "twice the timestep"),
    ({"solimp": (0.9, 0.95)}, "solimp"), ({"point_radius": 0.0}, "point_radius"),
    ({"limit_tol": float("nan")}, "limit_tol")])
def test_bad_options_are_refused(kw, match):
    with pytest.raises(InputError, match=match):
        MujocoOptions(**kw)


def test_controller_period_must_be_whole_timesteps(cp):
    with pytest.raises(InvalidStateError, match="whole number"):
        MujocoSimulator(cp, MujocoOptions(timestep=0.0015), dt=0.01)
    with pytest.raises(InvalidStateError, match="positive"):
        MujocoSimulator(cp, dt=0.0)
    assert MujocoSimulator(cp, MujocoOptions(timestep=0.002), dt=0.01).substeps == 5


def test_mujoco_is_imported_only_by_the_engine_and_its_absence_is_a_typed_error(cp, monkeypatch):
    code = ("import sys, contactmip.contact, contactmip.contact.mujoco_engine as e; "
            "e.mjcf(contactmip.contact.cartpole()); print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    monkeypatch.setitem(sys.modules, "mujoco", None)  # as if not installed
    with pytest.raises(EngineUnavailable, match="pip install mujoco"):
        MujocoSimulator(cp)
    assert issubclass(EngineUnavailable, ContactMipError)
    assert "<pair" in mjcf(cp)  # writing the model needs no MuJoCo
