"""Contact models from model files: the shipped files give exactly the models of the old Python
constructors, bad files fail with a typed error naming the field, and a third robot (a pendubot
beside a wall) simulates under LQR and trains end to end through LVIS."""
import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

import contactmip.contact.spec as spec
from contactmip.contact import (CartPoleConfig, ContactError, HumanoidConfig, ModelFileError,
                                Simulator, cartpole, humanoid, load_model, lqr)
from contactmip.errors import InputError

REFERENCE = Path(__file__).parent / "data" / "contact_spec_reference.json"
MODELS = Path(spec.__file__).parents[1] / "data" / "models"


def fields(cm, x) -> dict:
    """Every matrix and bound of a model, with its LCS at ``x`` and its LQR (as the fixture)."""
    d = {"name": cm.name, "contacts": [[c.point, c.surface.name, c.surface.point.tolist(),
                                        c.surface.normal.tolist(), c.surface.mu]
                                       for c in cm.contacts],
         "limited": cm.limited.tolist(), "input_names": cm.input_names, "dt": cm.dt,
         "horizon": cm.horizon, "forces": [cm.forces.normal, cm.forces.speed, cm.forces.joint],
         "lqr_contacts": list(cm.lqr_contacts), "penetration_tol": cm.penetration_tol,
         "bias": cm.bias, "joint_names": cm.robot.joint_names, "axes": cm.robot.axes.tolist(),
         "points": {k: cm.robot.point_positions(cm.x_star[: cm.n], [k])[0].tolist()
                    for k in cm.robot.points},
         "surfaces": sorted(cm.robot.surfaces), "total_mass": cm.robot.total_mass,
         "x_test": list(x)}
    for k in ("B", "u_lo", "u_hi", "v_max", "x_star", "u_star", "Q", "R", "q_lo", "q_hi"):
        d[k] = np.asarray(getattr(cm, k)).tolist()
    L = cm.lcs(np.array(x))
    for k in ("Ex", "Fx", "Fu", "Fw", "e0", "Yx", "Yw", "y0", "w_max"):
        d["lcs_" + k] = np.asarray(getattr(L, k)).tolist()
    d["lcs_pair_names"] = L.pair_names
    K = lqr(cm)
    d["lqr_K"], d["lqr_S"] = K.K.tolist(), K.S.tolist()
    return d


BUILT = {
    "cartpole": lambda: cartpole(), "cartpole-thesis": lambda: cartpole(CartPoleConfig.thesis()),
    "cartpole-frictionless": lambda: cartpole(CartPoleConfig.frictionless()),
    "humanoid": lambda: humanoid(),
    "humanoid-all": lambda: humanoid(HumanoidConfig(contacts="all")),
    "humanoid-nobase": lambda: humanoid(HumanoidConfig(base_limits=False)),
}


@pytest.mark.parametrize("name", sorted(BUILT))
def test_file_built_models_equal_the_old_constructors_exactly(name):
    """The fixture holds the models the Python constructors built at commit a8948a4, before
    the models moved into files: every field, the LCS at a test state and the LQR are equal,
    bit for bit."""
    ref = json.loads(REFERENCE.read_text())[name]
    new = fields(BUILT[name](), ref["x_test"])
    assert new.keys() == ref.keys()
    assert {k: v for k, v in new.items() if v != ref[k]} == {}


@pytest.mark.parametrize("name", ["cartpole", "humanoid"])
def test_load_model_by_name_by_path_and_from_a_copy_give_the_constructors_model(name, tmp_path):
    ref = json.loads(REFERENCE.read_text())[name]
    (tmp_path / "models").mkdir()
    shutil.copy(MODELS / f"{name}.toml", tmp_path / "models")
    shutil.copytree(MODELS.parent / "urdf", tmp_path / "urdf")  # the file's "../urdf/..."
    for source in (name, MODELS / f"{name}.toml", str(tmp_path / "models" / f"{name}.toml")):
        cm = load_model(source)
        assert fields(cm, ref["x_test"]) == ref


def test_config_changes_apply_to_the_joints_they_name():
    hm = humanoid(HumanoidConfig(limb_q_weight=2.0, base_v_max=(1.0, 2.0, 3.0), r=1e-3,
                                 nominal_arm=(0.3, 0.6), dt=0.1))
    j = hm.robot.joint_index
    q = np.diag(hm.Q)[: hm.n]
    for name in ("l_arm_rotation", "r_arm_extension", "l_leg_extension"):
        assert q[j(name)] == 2.0
    assert q[j("l_leg_rotation")] == q[j("r_leg_rotation")] == 0.1  # leg rotations keep theirs
    assert hm.v_max[[j("base_y"), j("base_z"), j("base_theta")]].tolist() == [1.0, 2.0, 3.0]
    assert np.array_equal(hm.R, 1e-3 * np.eye(11)) and hm.dt == 0.1
    assert hm.x_star[j("r_arm_rotation")] == 0.3 and hm.x_star[j("l_arm_extension")] == 0.6
    cp = cartpole(CartPoleConfig(v_max=(5.0, 6.0), horizon=7))
    assert cp.v_max.tolist() == [5.0, 6.0] and cp.horizon == 7
    with pytest.raises(ModelFileError, match="Q"):
        cartpole(CartPoleConfig(Q=(1.0, 2.0)))  # two entries for four states
    with pytest.raises(ModelFileError, match="contacts"):
        humanoid(HumanoidConfig(contacts="some"))


# -- bad files ---------------------------------------------------------------------------
def _set(path, value):
    def edit(d):
        *head, last = path
        for k in head:
            d = d[k]
        if value is DELETE:
            del d[last]
        else:
            d[last] = value
    return edit


DELETE = object()


def _full_q(d):
    for j in d["joints"].values():
        del j["Q"]
    d["Q"] = [1.0, 2.0, 3.0]


def _both_q(d):
    d["Q"] = [1.0, 1.0, 1.0, 1.0]


def _asym_q(d):
    for j in d["joints"].values():
        del j["Q"]
    d["Q"] = [[1.0, 0.5, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]


def _full_r(d):
    del d["inputs"][0]["R"]
    d["R"] = [[1.0, 0.0], [0.0, 1.0]]


def _offset_named_like_a_frame(d):
    d["points"]["upper_link"] = {"frame": "lower_link", "offset": [0.0, 0.0, 0.5]}


def _two_inputs_one_name(d):
    d["inputs"].append(dict(d["inputs"][0]))


# (case, edit of the pendubot's table, field named, words of the message, checked on the file
# alone: the robot is not built)
BAD = [
    ("missing URDF", _set(["urdf"], "nowhere.urdf"), "urdf", "does not exist", False),
    ("unknown frame", _set(["points", "tip", "frame"], "hand"), "points.tip.frame",
     "not a link or frame", False),
    ("unknown joint", _set(["joints", "wrist"], {"Q": [1.0, 1.0], "v_max": 1.0}),
     "joints.wrist", "not a joint", False),
    ("joint without table", _set(["joints", "elbow"], DELETE), "joints", "'elbow'", False),
    ("unknown input joint", _set(["inputs", 0, "joint"], "hip"), "inputs[0].joint",
     "not a joint", False),
    ("Q of wrong size", _full_q, "Q", "diagonal of 4 numbers", False),
    ("Q twice", _both_q, "joints.shoulder.Q", "not both", True),
    ("Q not symmetric", _asym_q, "Q", "symmetric", False),
    ("R twice", _set(["R"], [[1.0]]), "inputs[0].R", "not both", True),
    ("R of wrong size", _full_r, "R", "1 x 1 matrix", False),
    ("R not positive", _set(["inputs", 0, "R"], 0.0), "inputs[0].R", "> 0", True),
    ("zero dt", _set(["dt"], 0.0), "dt", "> 0", True),
    ("negative dt", _set(["dt"], -0.01), "dt", "> 0", True),
    ("dt as text", _set(["dt"], "0.02"), "dt", "a number", True),
    ("missing dt", _set(["dt"], DELETE), "dt", "is required", True),
    ("horizon not integer", _set(["horizon"], 2.5), "horizon", "integer >= 1", True),
    ("NaN bound", _set(["joints", "shoulder", "v_max"], math.nan), "joints.shoulder.v_max",
     "finite", True),
    ("infinite weight", _set(["joints", "elbow", "Q"], [math.inf, 1.0]), "joints.elbow.Q[0]",
     "finite", True),
    ("negative friction", _set(["surfaces", "wall", "mu"], -0.5), "surfaces.wall.mu", ">= 0",
     True),
    ("non-unit normal", _set(["surfaces", "wall", "normal"], [-2.0, 0.0]),
     "surfaces.wall.normal", "normalised it is [-1.0, 0.0]", True),
    ("zero normal", _set(["surfaces", "wall", "normal"], [0.0, 0.0]), "surfaces.wall.normal",
     "length is 0", True),
    ("3-D surface point", _set(["surfaces", "wall", "point"], [0.2, 0.0, 0.0]),
     "surfaces.wall.point", "2 numbers", True),
    ("unknown top-level key", _set(["horizn"], 10), "horizn", "unknown key", True),
    ("unknown joint key", _set(["joints", "shoulder", "vmax"], 1.0), "joints.shoulder.vmax",
     "unknown key", True),
    ("unknown surface key", _set(["surfaces", "wall", "friction"], 0.5),
     "surfaces.wall.friction", "unknown key", True),
    ("unknown force key", _set(["forces"], {"tangent": 1.0}), "forces.tangent", "unknown key",
     True),
    ("plane of one axis", _set(["plane"], ["x", "x"]), "plane", "two different", True),
    ("contact with unknown point", _set(["contacts"], [["knee", "wall"]]), "contacts[0]",
     "'knee' is not one of the points", True),
    ("contact with unknown surface", _set(["contacts"], [["tip", "floor"]]), "contacts[0]",
     "'floor' is not one of the surfaces", True),
    ("unknown contact set", _set(["contacts"], "all"), "contacts", "names no contact set", True),
    ("bad bias", _set(["bias"], "sideways"), "bias", "explicit, implicit", True),
    ("tilt of no joint", _set(["tilt"], "knee"), "tilt", "'knee' is not one of the joints", True),
    ("tilt not a name", _set(["tilt"], 1), "tilt", "must be", True),
    ("mirror not a boolean", _set(["mirror"], "yes"), "mirror", "true or false", True),
    ("negative effort", _set(["inputs", 0, "effort"], -1.0), "inputs[0].effort", ">= 0", True),
    ("duplicate input", _two_inputs_one_name, "inputs", "used twice", True),
    ("lqr contact not a point", _set(["lqr_contacts"], ["foot"]), "lqr_contacts",
     "point names", True),
    ("nominal beyond limits", _set(["joints", "elbow", "q_star"], 3.0), "joints.elbow.q_star",
     "outside the URDF's limits", False),
    ("nominal input beyond effort", _set(["inputs", 0, "u_star"], 50.0), "inputs[0].u_star",
     "beyond the effort", False),
    ("offset point named like a frame", _offset_named_like_a_frame, "points.upper_link",
     "rename it", False),
    ("dagger not a table", _set(["dagger"], 3), "dagger", "must be a table", True),
    ("dagger unknown key", _set(["dagger"], {"rollout": 3}), "dagger.rollout", "unknown key",
     True),
    ("dagger zero rollouts", _set(["dagger"], {"rollouts": 0}), "dagger.rollouts",
     "integer >= 1", True),
    ("dagger fractional steps", _set(["dagger"], {"steps": 2.5}), "dagger.steps",
     "integer >= 1", True),
    ("dagger negative ramp", _set(["dagger"], {"sigma_ramp": -1}), "dagger.sigma_ramp",
     "integer >= 0", True),
    ("dagger push of no joint", _set(["dagger"], {"pushed": ["knee"]}), "dagger.pushed",
     "'knee' is not one of the joints", True),
    ("dagger push twice", _set(["dagger"], {"pushed": ["shoulder", "shoulder"]}),
     "dagger.pushed", "twice", True),
    ("dagger negative noise", _set(["dagger"], {"v_sigmas": [0.1, -1.0]}), "dagger.v_sigmas[1]",
     ">= 0", True),
    ("dagger no noise", _set(["dagger"], {"v_sigmas": []}), "dagger.v_sigmas", "non-empty",
     True),
    ("dagger NaN posture noise", _set(["dagger"], {"q_sigma": math.nan}), "dagger.q_sigma",
     "finite", True),
    ("dagger expert share above 1", _set(["dagger"], {"expert_prob": 1.5}), "dagger.expert_prob",
     "[0, 1]", True),
    ("dagger zero tick limit", _set(["dagger"], {"onestep_time_limit": 0.0}),
     "dagger.onestep_time_limit", "> 0", True),
    ("training unknown key", _set(["training"], {"epoch": 3}), "training.epoch", "unknown key",
     True),
    ("training zero epochs", _set(["training"], {"epochs": 0}), "training.epochs",
     "integer >= 1", True),
    ("training negative L2", _set(["training"], {"weight_decay": -1e-3}),
     "training.weight_decay", ">= 0", True),
    ("training zero step", _set(["training"], {"lr": 0.0}), "training.lr", "> 0", True),
    ("training empty layers", _set(["training"], {"hidden": []}), "training.hidden",
     "non-empty", True),
    ("training zero-width layer", _set(["training"], {"hidden": [24, 0]}), "training.hidden[1]",
     "integer >= 1", True),
    ("training unknown scales", _set(["training"], {"scales": "data"}), "training.scales",
     "first, model", True),
    ("training unknown prior", _set(["training"], {"prior": "mpc"}), "training.prior",
     "none, lqr", True),
]


@pytest.mark.parametrize("case, edit, field, words, alone", BAD, ids=[b[0] for b in BAD])
def test_a_bad_model_file_names_its_file_and_field(case, edit, field, words, alone, tmp_path,
                                                   monkeypatch):
    d = tomllib.loads((MODELS / "pendubot.toml").read_text())
    d["urdf"] = str(MODELS.parent / "urdf" / "pendubot.urdf")
    edit(d)
    path = tmp_path / "robot.toml"
    path.write_text(_toml(d))
    if alone:  # the field's check comes before the URDF is read
        monkeypatch.setattr(spec, "load_urdf", lambda p: pytest.fail("URDF read"))
    monkeypatch.setattr(spec, "Robot", lambda *a: pytest.fail("robot built before the checks"))
    with pytest.raises(ModelFileError) as err:
        load_model(path)
    e = err.value
    assert isinstance(e, InputError) and isinstance(e, ContactError)
    assert (e.path, e.field) == (str(path), field)
    assert words in e.problem and str(e).startswith(f"{path}: {field}: ")


def test_a_penetrating_nominal_posture_is_an_error(tmp_path):
    d = tomllib.loads((MODELS / "pendubot.toml").read_text())
    d["urdf"] = str(MODELS.parent / "urdf" / "pendubot.urdf")
    d["surfaces"]["wall"]["point"] = [-0.1, 0.0]  # the upright tip (x = 0) is 0.1 m inside
    (tmp_path / "m.toml").write_text(_toml(d))
    with pytest.raises(ModelFileError, match="tip-wall 0.1 m inside"):
        load_model(tmp_path / "m.toml")


def test_unreadable_files_and_unknown_names(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("dt = = 1\n")
    with pytest.raises(ModelFileError, match="not valid TOML") as err:
        load_model(bad)
    assert err.value.field is None and err.value.path == str(bad)
    with pytest.raises(ModelFileError, match="no such model file"):
        load_model(tmp_path / "none.toml")
    with pytest.raises(ModelFileError, match="unknown model 'walker'.*cartpole, humanoid"):
        load_model("walker")
    (tmp_path / "junk.urdf").write_text("<robot><link></robot>")
    d = tomllib.loads((MODELS / "pendubot.toml").read_text())
    d["urdf"] = "junk.urdf"  # relative to the model file
    (tmp_path / "m.toml").write_text(_toml(d))
    with pytest.raises(ModelFileError, match="urdf: .*not a URDF"):
        load_model(tmp_path / "m.toml")


def _toml(d, prefix="") -> str:
    """A TOML text of the model tables used here (the stdlib reads TOML but does not write it)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.extend((k, x, True) for x in v)
        else:
            lines.append(f"{json.dumps(k)} = {value(v)}")
    for t in tables:
        name = prefix + json.dumps(t[0])
        if len(t) == 3:
            lines.append(f"[[{name}]]\n" + _toml(t[1]))
        else:
            lines.append(f"[{name}]\n" + _toml(t[1], name + "."))
    return "\n".join(lines) + "\n"


# -- the pendubot beside a wall -------------------------------------------------------------
def test_pendubot_tip_is_the_offset_point_of_the_lower_link():
    cm = load_model("pendubot")
    rng = np.random.default_rng(5)
    for q in rng.uniform(-1.5, 1.5, size=(5, 2)):
        tip = cm.robot.point_positions(q, ["tip"])[0]
        by_hand = [np.sin(q[0]) + np.sin(q[0] + q[1]), np.cos(q[0]) + np.cos(q[0] + q[1])]
        np.testing.assert_allclose(tip, by_hand, atol=1e-12)
    assert (cm.nx, cm.nu, cm.robot.total_mass) == (4, 1, 2.0)
    assert cm.gaps(cm.x_star).tolist() == pytest.approx([0.2])


@pytest.mark.parametrize("push, touches", [([0.2, 0.0], False), ([0.7, 0.0], True)])
def test_pendubot_lqr_comes_back_from_a_push_with_its_contact_rows_satisfied(push, touches):
    """A small push stays clear of the wall; a larger one leans the tip on it (the wall takes
    force) and LQR still brings the pendubot back upright."""
    cm = load_model("pendubot")
    traj = Simulator(cm, dt=0.01).rollout(np.r_[0.0, 0.0, push], lqr(cm, dt=0.01), 400)
    assert traj.verify().ok
    assert np.abs(traj.x[-1]).max() < 1e-2
    assert (traj.normal_forces().max() > 0) == touches


def test_pendubot_trains_end_to_end_through_lvis(tmp_path):
    """One DAgger iteration at the smallest budget of tests/test_lvis_run.py, from the file."""
    from contactmip.lvis.collect import LocalPool
    from contactmip.lvis.dagger import DaggerConfig
    from contactmip.lvis.nets import TrainConfig
    from contactmip.lvis.run import RunConfig, RunDir, train
    from contactmip.lvis.sample import SampleConfig
    cfg = RunConfig(model=str(MODELS / "pendubot.toml"), seed=1, mirror=False, hidden=(8,),
                    sample=SampleConfig(time_limit=2.0, params=(("limits/nodes", 20),)),
                    dagger=DaggerConfig(rollouts=2, steps=3, q_sigma=0.1, v_sigmas=(0.5,)),
                    train=TrainConfig(epochs=1, batch_size=8))
    run = RunDir(tmp_path / "run", cfg)
    summary = train(run, 5.0, LocalPool(1), progress=False, iterations=1)
    samples = run.dataset.samples()
    assert summary == {"iteration": 1, "samples": 6, "trained_on": 6, "partial": []}
    assert all(len(s.x0) == 4 and s.J_lb <= s.J_ub + 1e-9 for s in samples)
    nets = run.nets()
    assert np.isfinite(nets["cost"](np.zeros(4))).all()
    assert nets["policy"](np.zeros(4)).shape[-1] == 1
    with pytest.raises(ModelFileError, match="no such model file"):
        RunConfig(model=str(tmp_path / "none.toml"))


def test_tilt_and_mirror_come_from_the_files():
    """DAgger's tilt joint and the mirror symmetry are declared by each shipped file."""
    cp, hm, pb = (load_model(n) for n in ("cartpole", "humanoid", "pendubot"))
    assert (cp.tilt, cp.mirror) == (cp.robot.joint_names.index("pole_pivot"), True)
    assert (hm.tilt, hm.mirror) == (hm.robot.joint_names.index("base_theta"), False)
    assert (pb.tilt, pb.mirror) == (pb.robot.joint_names.index("shoulder"), False)
