"""Contact models from a model file: a TOML table naming a URDF, its contact points and surfaces,
inputs, nominal state, cost and bounds (the format is described field by field in
``docs/model-files.md``).

:func:`load_model` takes a shipped model's name (``contactmip/data/models/NAME.toml``) or a
path. Every field is checked before the model is built; a bad one raises
:class:`~.errors.ModelFileError` naming the file, the field and what is wrong.
"""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import ModelFileError, URDFError
from .model import ContactModel, ContactPair, ForceBounds
from .params import Parameter
from .robot import AXES, Robot, Surface, load_urdf

UNIT_TOL = 1e-6  # a normal within this of unit length is normalised, any other is an error
BIASES = ("explicit", "implicit")  # see contact.lcs


def models_dir() -> Path:
    return Path(str(resources.files("contactmip") / "data" / "models"))


def shipped() -> list[str]:
    """Names of the model files shipped in ``contactmip/data/models``."""
    return sorted(p.stem for p in models_dir().glob("*.toml"))


def model_path(name_or_path) -> Path:
    """The file of a shipped model's name, or the given path (which must be a file)."""
    s = str(name_or_path)
    if isinstance(name_or_path, Path) or s.endswith(".toml") or "/" in s or "\\" in s:
        path = Path(s)
        if not path.is_file():
            raise ModelFileError(path, None, "no such model file")
        return path
    if s not in shipped():
        raise ModelFileError(None, None, f"unknown model {s!r}: not a shipped model "
                                         f"({', '.join(shipped())}) nor a .toml model file")
    return models_dir() / f"{s}.toml"


def read(path) -> dict:
    """The raw TOML table of a model file (only its syntax is checked here)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(path, None, f"not valid TOML ({err})") from None
    except OSError as err:
        raise ModelFileError(path, None, f"cannot be read ({err.strerror or err})") from None


def load_model(name_or_path) -> ContactModel:
    """The contact model of a shipped name (``"cartpole"``) or of a model file's path."""
    path = model_path(name_or_path)
    return build(read(path), path)


@dataclass(frozen=True)
class GridAxis:
    """One axis of an evaluation grid: the initial velocity of ``joint`` over
    ``linspace(lo, hi, count)``."""

    joint: str
    lo: float
    hi: float
    count: int

    @property
    def state(self) -> str:
        """The state coordinate the axis sets (``v[joint]``)."""
        return f"v[{self.joint}]"


@dataclass(frozen=True)
class EvalProtocol:
    """A model file's ``[evaluation]`` table (thesis 5.4.1, 5.4.2): a grid of initial
    velocities from the nominal state, and when a run counts as stabilised (accumulated cost
    below ``max_cost`` and, at the end, ``|x[s] - x_star[s]| <= tol`` for each ``(s, tol)`` of
    ``final``)."""

    axes: tuple[GridAxis, GridAxis]
    max_cost: float
    final: tuple[tuple[str, float], ...]
    recovery: tuple[tuple[str, float], ...]  # initial velocities (v[joint], value) of the
    # animated run (Figs. 5-6, 5-10); empty: none declared


def evaluation(name_or_path) -> EvalProtocol:
    """The evaluation protocol a model file declares; a file without an ``[evaluation]`` table
    raises :class:`~.errors.ModelFileError`."""
    path = model_path(name_or_path)
    spec = _Fields(path).check(copy.deepcopy(read(path)))
    if spec["evaluation"] is None:
        raise ModelFileError(path, "evaluation", "the model file declares no [evaluation] table "
                                                 "(its grid and stabilised rule, "
                                                 "docs/model-files.md), so it cannot be evaluated")
    return spec["evaluation"]


def learning_setup(name_or_path) -> tuple[dict, dict]:
    """The ``[dagger]`` and ``[training]`` fields a model file declares (each ``{}`` when absent)."""
    path = model_path(name_or_path)
    spec = _Fields(path).check(copy.deepcopy(read(path)))
    return spec["dagger"], spec["training"]


def build(data: dict, path, config: object = None) -> ContactModel:
    """The :class:`ContactModel` of a model file's table ``data`` read from ``path`` (relative
    URDF paths are taken from its folder); ``config`` is kept as the model's ``config``."""
    path = Path(path)
    spec = _Fields(path).check(copy.deepcopy(data))
    urdf = Path(spec["urdf"])
    urdf = urdf if urdf.is_absolute() else path.parent / urdf
    return _Builder(path, spec, urdf).model(config)


class _Fields:
    """Checks of a model file's table on its own (types, ranges, names, keys)."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str | None, problem: str):
        raise ModelFileError(self.path, field, problem)

    def keys(self, table, field: str | None, required: tuple, optional: dict) -> dict:
        """``table`` with the optional defaults filled in; unknown or missing keys fail."""
        if not isinstance(table, dict):
            self.fail(field, f"must be a table, not {type(table).__name__}")
        unknown = sorted(set(table) - set(required) - set(optional))
        where = (lambda k: f"{field}.{k}") if field else (lambda k: k)
        if unknown:
            self.fail(where(unknown[0]), f"unknown key; allowed keys are "
                                         f"{', '.join(sorted((*required, *optional)))}")
        missing = [k for k in required if k not in table]
        if missing:
            self.fail(where(missing[0]), "is required")
        return {**optional, **table}

    def named(self, table, field: str) -> dict:
        """A table of named entries (joints, points, surfaces, contact sets)."""
        if not isinstance(table, dict):
            self.fail(field, f"must be a table of named entries, not {type(table).__name__}")
        return table

    def number(self, v, field: str, lo: float | None = None, strict: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(field, f"must be a number, not {v!r}")
        if not math.isfinite(v):
            self.fail(field, f"must be finite, not {v!r}")
        if lo is not None and (v <= lo if strict else v < lo):
            self.fail(field, f"must be {'>' if strict else '>='} {lo:g}, not {v!r}")
        return float(v)

    def vector(self, v, field: str, size: int | None, lo=None) -> list[float]:
        if not isinstance(v, list) or (size is not None and len(v) != size):
            self.fail(field, f"must be a list of {size or 'some'} numbers, not {v!r}")
        return [self.number(x, f"{field}[{i}]", lo) for i, x in enumerate(v)]

    def string(self, v, field: str, choices=None) -> str:
        if not isinstance(v, str) or not v:
            self.fail(field, f"must be a non-empty string, not {v!r}")
        if choices is not None and v not in choices:
            self.fail(field, f"must be one of {', '.join(choices)}, not {v!r}")
        return v

    def matrix(self, v, field: str) -> list[list[float]] | list[float]:
        """A diagonal (list of numbers >= 0) or a full matrix (list of rows); sizes are
        checked once the URDF is known."""
        if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
            return [self.vector(r, f"{field}[{i}]", None) for i, r in enumerate(v)]
        return self.vector(v, field, None, lo=0.0)

    def pairs(self, v, field: str) -> list[tuple[str, str]]:
        if not isinstance(v, list) or not v:
            self.fail(field, f"must be a non-empty list of [point, surface] pairs, not {v!r}")
        out = []
        for i, p in enumerate(v):
            if not (isinstance(p, list) and len(p) == 2 and all(isinstance(s, str) for s in p)):
                self.fail(f"{field}[{i}]", f"must be a [point, surface] pair of names, not {p!r}")
            if tuple(p) in out:
                self.fail(f"{field}[{i}]", f"pair {p} is listed twice")
            out.append(tuple(p))
        return out

    def check(self, data: dict) -> dict:
        top = self.keys(data, None, ("urdf", "plane", "dt", "horizon", "joints", "inputs",
                                     "points", "surfaces", "contacts"),
                        {"name": self.path.stem, "Q": None, "R": None, "contact_sets": {},
                         "lqr_contacts": [], "forces": {}, "penetration_tol": 1e-3,
                         "bias": "explicit", "tilt": None, "mirror": False,
                         "evaluation": None, "parameters": {}, "dagger": {}, "training": {}})
        top["name"] = self.string(top["name"], "name")
        top["urdf"] = self.string(top["urdf"], "urdf")
        plane = top["plane"]
        if not (isinstance(plane, list) and len(plane) == 2 and all(a in AXES for a in plane)
                and plane[0] != plane[1]):
            self.fail("plane", f"must be two different world axes out of x, y, z, not {plane!r}")
        top["dt"] = self.number(top["dt"], "dt", 0.0, strict=True)
        h = top["horizon"]
        if isinstance(h, bool) or not isinstance(h, int) or h < 1:
            self.fail("horizon", f"must be an integer >= 1, not {h!r}")
        top["penetration_tol"] = self.number(top["penetration_tol"], "penetration_tol", 0.0,
                                             strict=True)
        top["bias"] = self.string(top["bias"], "bias", BIASES)
        if top["tilt"] is not None:
            top["tilt"] = self.string(top["tilt"], "tilt")
        if not isinstance(top["mirror"], bool):
            self.fail("mirror", f"must be true or false, not {top['mirror']!r}")
        forces = self.keys(top["forces"], "forces", (), vars(ForceBounds()))
        top["forces"] = ForceBounds(**{k: self.number(v, f"forces.{k}", 0.0, strict=True)
                                       for k, v in forces.items()})
        full_q, full_r = top["Q"] is not None, top["R"] is not None
        if full_q:
            top["Q"] = self.matrix(top["Q"], "Q")
        if full_r:
            top["R"] = self.matrix(top["R"], "R")

        joints = self.named(top["joints"], "joints")
        if not joints:
            self.fail("joints", "must have a table for every joint of the URDF")
        for name, j in joints.items():
            f = f"joints.{name}"
            j = joints[name] = self.keys(j, f, ("v_max",) + (() if full_q else ("Q",)),
                                         {"q_star": 0.0, "limits": False, "Q": None})
            j["v_max"] = self.number(j["v_max"], f"{f}.v_max", 0.0, strict=True)
            j["q_star"] = self.number(j["q_star"], f"{f}.q_star")
            if not isinstance(j["limits"], bool):
                self.fail(f"{f}.limits", f"must be true or false, not {j['limits']!r}")
            if full_q and j["Q"] is not None:
                self.fail(f"{f}.Q", "give the cost either as the full Q or per joint, not both")
            if not full_q:
                j["Q"] = self.vector(j["Q"], f"{f}.Q", 2, lo=0.0)

        inputs = top["inputs"]
        if not isinstance(inputs, list) or not inputs:
            self.fail("inputs", "must be a non-empty array of [[inputs]] tables")
        for i, u in enumerate(inputs):
            f = f"inputs[{i}]"
            u = inputs[i] = self.keys(u, f, ("name", "joint") + (() if full_r else ("R",)),
                                      {"effort": None, "u_star": 0.0, "R": None})
            u["name"] = self.string(u["name"], f"{f}.name")
            u["joint"] = self.string(u["joint"], f"{f}.joint")
            if u["effort"] is not None:
                u["effort"] = self.number(u["effort"], f"{f}.effort", 0.0)
            u["u_star"] = self.number(u["u_star"], f"{f}.u_star")
            if full_r and u["R"] is not None:
                self.fail(f"{f}.R", "give the cost either as the full R or per input, not both")
            if not full_r:
                u["R"] = self.number(u["R"], f"{f}.R", 0.0, strict=True)
        names = [u["name"] for u in inputs]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            self.fail("inputs", f"input name {dup!r} is used twice")

        points = self.named(top["points"], "points")
        if not points:
            self.fail("points", "must name at least one contact point")
        for name, p in points.items():
            f = f"points.{name}"
            p = points[name] = self.keys(p, f, (), {"frame": name, "offset": [0.0, 0.0, 0.0]})
            p["frame"] = self.string(p["frame"], f"{f}.frame")
            p["offset"] = self.vector(p["offset"], f"{f}.offset", 3)

        surfaces = self.named(top["surfaces"], "surfaces")
        if not surfaces:
            self.fail("surfaces", "must name at least one surface")
        for name, s in surfaces.items():
            f = f"surfaces.{name}"
            s = self.keys(s, f, ("point", "normal", "mu"), {})
            normal = np.array(self.vector(s["normal"], f"{f}.normal", 2))
            length = float(np.linalg.norm(normal))
            if abs(length - 1.0) > UNIT_TOL:
                hint = f"; normalised it is {(normal / length).tolist()}" if length > 0 else ""
                self.fail(f"{f}.normal", f"must be a unit vector, its length is {length:.6g}"
                                         f"{hint}")
            surfaces[name] = Surface(name, np.array(self.vector(s["point"], f"{f}.point", 2)),
                                     normal / length, self.number(s["mu"], f"{f}.mu", 0.0))

        sets = self.named(top["contact_sets"], "contact_sets")
        for name, v in sets.items():
            sets[name] = self.pairs(v, f"contact_sets.{name}")
        if isinstance(top["contacts"], str):
            if top["contacts"] not in sets:
                self.fail("contacts", f"names no contact set (contact_sets: "
                                      f"{', '.join(sets) or 'none'})")
            top["contacts"] = sets[top["contacts"]]
        else:
            top["contacts"] = self.pairs(top["contacts"], "contacts")
        for name, pairs in [("contacts", top["contacts"])] + [(f"contact_sets.{k}", v)
                                                               for k, v in sets.items()]:
            for i, (p, s) in enumerate(pairs):
                if p not in points:
                    self.fail(f"{name}[{i}]", f"{p!r} is not one of the points "
                                              f"({', '.join(points)})")
                if s not in surfaces:
                    self.fail(f"{name}[{i}]", f"{s!r} is not one of the surfaces "
                                              f"({', '.join(surfaces)})")
        if top["tilt"] is not None and top["tilt"] not in joints:
            self.fail("tilt", f"{top['tilt']!r} is not one of the joints ({', '.join(joints)})")
        params = self.named(top["parameters"], "parameters")
        for name, p in params.items():
            f = f"parameters.{name}"
            p = params[name] = self.keys(p, f, ("surfaces", "range"), {})
            if not (isinstance(p["surfaces"], list) and p["surfaces"]
                    and all(isinstance(s, str) for s in p["surfaces"])):
                self.fail(f"{f}.surfaces", f"must be a non-empty list of surface names, not "
                                           f"{p['surfaces']!r}")
            for s in p["surfaces"]:
                if s not in surfaces:
                    self.fail(f"{f}.surfaces", f"{s!r} is not one of the surfaces "
                                               f"({', '.join(surfaces)})")
            lo, hi = self.vector(p["range"], f"{f}.range", 2)
            if not 0 < lo < hi:
                self.fail(f"{f}.range", f"must be [low, high] with 0 < low < high, not "
                                        f"{p['range']!r}")
            dist = {s: float(-surfaces[s].normal @ surfaces[s].point) for s in p["surfaces"]}
            if max(dist.values()) - min(dist.values()) > 1e-9 or min(dist.values()) <= 0:
                self.fail(f"{f}.surfaces", f"must all lie at one distance > 0 from the origin "
                                           f"(the parameter's value); they are at {dist}")
            params[name] = Parameter(name, tuple(p["surfaces"]), lo, hi,
                                     next(iter(dist.values())))
        lqr = top["lqr_contacts"]
        if not isinstance(lqr, list) or any(p not in points for p in lqr):
            self.fail("lqr_contacts", f"must be a list of point names ({', '.join(points)}), "
                                      f"not {lqr!r}")
        if top["evaluation"] is not None:
            top["evaluation"] = self.evaluation(top["evaluation"], joints)
        top["dagger"], top["training"] = self.learning(top["dagger"], top["training"], joints)
        return top

    def integer(self, v, field: str, lo: int) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            self.fail(field, f"must be an integer >= {lo}, not {v!r}")
        return v

    def learning(self, dagger, training, joints: dict) -> tuple[dict, dict]:
        """The ``[dagger]`` and ``[training]`` tables: the fields of ``lvis.DaggerConfig`` and
        ``lvis.TrainConfig`` (and the nets' ``hidden`` layers) the model's LVIS runs start from
        (each absent field: the default, the original's cart-pole set-up)."""
        def names(v, f):
            if not (isinstance(v, list) and all(isinstance(j, str) for j in v)):
                self.fail(f, f"must be a list of joint names, not {v!r}")
            for j in v:
                if j not in joints:
                    self.fail(f, f"{j!r} is not one of the joints ({', '.join(joints)})")
            if len(set(v)) != len(v):
                self.fail(f, "names a joint twice")
            return tuple(v)

        def sigmas(v, f):
            if not (isinstance(v, list) and v):
                self.fail(f, f"must be a non-empty list of numbers >= 0, not {v!r}")
            return tuple(self.vector(v, f, None, lo=0.0))

        def hidden(v, f):
            if not (isinstance(v, list) and v):
                self.fail(f, f"must be a non-empty list of layer sizes, not {v!r}")
            return tuple(self.integer(h, f"{f}[{i}]", 1) for i, h in enumerate(v))

        def probability(v, f):
            if self.number(v, f, 0.0) > 1:
                self.fail(f, f"must be in [0, 1], not {v!r}")
            return float(v)

        checks = {
            "dagger": {"rollouts": lambda v, f: self.integer(v, f, 1),
                       "steps": lambda v, f: self.integer(v, f, 1),
                       "sigma_ramp": lambda v, f: self.integer(v, f, 0),
                       "q_sigma": lambda v, f: self.number(v, f, 0.0),
                       "v_sigmas": sigmas, "pushed": names, "expert_prob": probability,
                       "theta_max": lambda v, f: self.number(v, f, 0.0, strict=True),
                       "onestep_time_limit": lambda v, f: self.number(v, f, 0.0, strict=True)},
            "training": {"epochs": lambda v, f: self.integer(v, f, 1),
                         "batch_size": lambda v, f: self.integer(v, f, 1),
                         "lr": lambda v, f: self.number(v, f, 0.0, strict=True),
                         "weight_decay": lambda v, f: self.number(v, f, 0.0),
                         "scales": lambda v, f: self.string(v, f, ("first", "model")),
                         "prior": lambda v, f: self.string(v, f, ("none", "lqr")),
                         "hidden": hidden}}
        out = []
        for table, value in (("dagger", dagger), ("training", training)):
            self.keys(value, table, (), dict.fromkeys(checks[table]))  # a table of known keys
            out.append({k: checks[table][k](v, f"{table}.{k}") for k, v in sorted(value.items())})
        return out[0], out[1]

    def evaluation(self, table, joints: dict) -> EvalProtocol:
        """The ``[evaluation]`` table: two velocity axes of different joints, a cost threshold
        > 0, final-state tolerances > 0 on named state coordinates and the animated run's
        initial velocities."""
        t = self.keys(table, "evaluation", ("axes", "max_cost"), {"final": {}, "recovery": {}})
        axes = t["axes"]
        if not isinstance(axes, list) or len(axes) != 2:
            self.fail("evaluation.axes", "must be two [[evaluation.axes]] tables (a 2-D grid)")
        out = []
        for i, a in enumerate(axes):
            f = f"evaluation.axes[{i}]"
            a = self.keys(a, f, ("velocity", "range", "count"), {})
            joint = self.string(a["velocity"], f"{f}.velocity", tuple(joints))
            lo, hi = self.vector(a["range"], f"{f}.range", 2)
            if not lo < hi:
                self.fail(f"{f}.range", f"must be [low, high] with low < high, not {a['range']!r}")
            n = a["count"]
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                self.fail(f"{f}.count", f"must be an integer >= 1, not {n!r}")
            out.append(GridAxis(joint, lo, hi, n))
        if out[0].joint == out[1].joint:
            self.fail("evaluation.axes", f"both axes set the velocity of {out[0].joint!r}")
        names = [f"{c}[{j}]" for c in "qv" for j in joints]
        final = self.named(t["final"], "evaluation.final")
        for k, tol in final.items():
            if k not in names:
                self.fail(f"evaluation.final.{k}", f"is not a state coordinate (they are "
                                                   f"{', '.join(names)})")
            final[k] = self.number(tol, f"evaluation.final.{k}", 0.0, strict=True)
        recovery = self.named(t["recovery"], "evaluation.recovery")
        for k, v in recovery.items():
            f = f"evaluation.recovery.{k}"
            joint = k[2:-1] if k.startswith("v[") and k.endswith("]") else None
            if joint not in joints:
                self.fail(f, f"is not a velocity coordinate (v[joint] of {', '.join(joints)})")
            recovery[k] = self.number(v, f)
        return EvalProtocol(tuple(out), self.number(t["max_cost"], "evaluation.max_cost", 0.0,
                                                  strict=True),
                            tuple(final.items()), tuple(recovery.items()))


class _Builder:
    """Checks of a model file's fields against its URDF, then the model."""

    def __init__(self, path: Path, spec: dict, urdf: Path):
        self.path, self.spec, self.urdf = path, spec, urdf

    def fail(self, field: str, problem: str):
        raise ModelFileError(self.path, field, problem)

    def square(self, m, field: str, size: int, definite: bool) -> np.ndarray:
        full = bool(m) and isinstance(m[0], list)
        if len(m) != size or (full and any(len(r) != size for r in m)):
            self.fail(field, f"must be a diagonal of {size} numbers or a {size} x {size} "
                             f"matrix (rows of {size}), not {len(m)} entries")
        M = np.array(m, dtype=float) if full else np.diag(np.array(m, dtype=float))
        if not np.allclose(M, M.T, rtol=0, atol=1e-12 * (1 + np.abs(M).max())):
            self.fail(field, "must be symmetric")
        low = float(np.linalg.eigvalsh(M).min())
        if low < -1e-12 * (1 + np.abs(M).max()) or (definite and low <= 0):
            self.fail(field, f"must be positive {'definite' if definite else 'semidefinite'} "
                             f"(smallest eigenvalue {low:.3g})")
        return M

    def model(self, config) -> ContactModel:
        s = self.spec
        try:
            pm = load_urdf(self.urdf)
        except URDFError as err:
            self.fail("urdf", str(err))
        names = list(pm.names)[1:]
        for j in s["joints"]:
            if j not in names:
                self.fail(f"joints.{j}", f"is not a joint of {self.urdf.name} (its joints: "
                                         f"{', '.join(names)})")
        missing = [j for j in names if j not in s["joints"]]
        if missing:
            self.fail("joints", f"has no table for the URDF joint {missing[0]!r} "
                                f"(every joint needs its v_max)")
        for i, u in enumerate(s["inputs"]):
            if u["joint"] not in names:
                self.fail(f"inputs[{i}].joint", f"{u['joint']!r} is not a joint of "
                                                f"{self.urdf.name} (its joints: "
                                                f"{', '.join(names)})")
        for name, p in s["points"].items():
            if not pm.existFrame(p["frame"]):
                self.fail(f"points.{name}.frame", f"{p['frame']!r} is not a link or frame of "
                                                  f"{self.urdf.name}")
            if (name != p["frame"] or any(p["offset"])) and pm.existFrame(name):
                self.fail(f"points.{name}", f"an offset point may not take the name of a frame "
                                            f"of {self.urdf.name}; rename it")
        n, nu = len(names), len(s["inputs"])
        effort_urdf = np.array(pm.effortLimit)
        lo, hi = np.array(pm.lowerPositionLimit), np.array(pm.upperPositionLimit)
        joints = [s["joints"][j] for j in names]
        q_star = np.array([j["q_star"] for j in joints])
        for k, j in enumerate(names):
            if not lo[k] <= q_star[k] <= hi[k]:
                self.fail(f"joints.{j}.q_star", f"{q_star[k]:g} is outside the URDF's limits "
                                                f"[{lo[k]:g}, {hi[k]:g}]")
        B = np.zeros((n, nu))
        effort = np.zeros(nu)
        for i, u in enumerate(s["inputs"]):
            k = names.index(u["joint"])
            B[k, i] = 1.0
            effort[i] = effort_urdf[k] if u["effort"] is None else u["effort"]
            if abs(u["u_star"]) > effort[i]:
                self.fail(f"inputs[{i}].u_star", f"{u['u_star']:g} is beyond the effort limit "
                                                 f"{effort[i]:g}")
        Q = self.square(s["Q"] if s["Q"] is not None else
                        [j["Q"][0] for j in joints] + [j["Q"][1] for j in joints], "Q", 2 * n,
                        definite=False)
        R = self.square(s["R"] if s["R"] is not None else [u["R"] for u in s["inputs"]], "R",
                        nu, definite=True)
        robot = Robot(self.urdf, s["plane"], s["surfaces"],
                      {k: (p["frame"], p["offset"]) for k, p in s["points"].items()})
        cm = ContactModel(
            name=s["name"], robot=robot,
            contacts=[ContactPair(p, robot.surfaces[f]) for p, f in s["contacts"]],
            limited=np.array([k for k, j in enumerate(joints) if j["limits"]], dtype=int), B=B,
            u_lo=-effort, u_hi=effort, v_max=np.array([j["v_max"] for j in joints]),
            x_star=np.concatenate([q_star, np.zeros(n)]),
            u_star=np.array([u["u_star"] for u in s["inputs"]]), dt=s["dt"],
            horizon=s["horizon"], Q=Q, R=R, input_names=[u["name"] for u in s["inputs"]],
            forces=s["forces"], lqr_contacts=tuple(s["lqr_contacts"]),
            penetration_tol=s["penetration_tol"], bias=s["bias"],
            tilt=None if s["tilt"] is None else names.index(s["tilt"]),
            mirror=s["mirror"], config=config, parameters=dict(s["parameters"]))
        gaps = cm.gaps(cm.x_star)
        if (gaps < -cm.penetration_tol).any():
            i = int(np.argmin(gaps))
            self.fail("joints", f"the nominal posture puts contact {cm.contacts[i].name} "
                                f"{-gaps[i]:.4g} m inside its surface")
        return cm
