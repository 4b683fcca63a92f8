"""Planar humanoid "Box Atlas" (thesis 5.2.1, Fig. 5-1): 22 states, 11 inputs.

Planar floating base ``[y, z, theta]``; two arms and two legs, each a revolute then a prismatic
joint with position limits; a floor (z = 0) and a wall (y = +1), mu = 1. The three base inputs
exist (11 inputs, as in the thesis and the original) but their effort limits are zero.
Parameters are those of LearningMPC.jl's Box Atlas (``boxatlas.jl``), in the shipped model file
``contactmip/data/models/humanoid.toml`` (which cites each number) and ``humanoid.urdf``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from ..model import ContactModel, ForceBounds
from ..robot import urdf_path
from ..spec import build, model_path, read

BASE = ("base_y", "base_z", "base_theta")
ARMS, LEGS = ("l_arm", "r_arm"), ("l_leg", "r_leg")
LIMBS = ARMS + LEGS


@dataclass(frozen=True)
class HumanoidConfig:
    """Changes to the shipped model file; ``None`` keeps the file's value (the original code's
    numbers, LearningMPC.jl ``boxatlas.jl``, given in brackets)."""

    urdf: str | None = None  # a URDF in contactmip/data/urdf instead of humanoid.urdf
    contacts: str | None = None  # a contact set of the file: "original" (default) or "all"
    base_limits: bool = True  # base limits +-10 as complementarity pairs, as the original did
    dt: float | None = None  # (0.05)
    horizon: int | None = None  # (10)
    base_q_weight: tuple[float, float, float] | None = None  # (1, 100, 800)
    limb_q_weight: float | None = None  # (0.5)
    leg_rotation_weight: float | None = None  # (0.1)
    v_weight: float | None = None  # limbs (0.5)
    base_v_weight: tuple[float, float, float] | None = None  # (20, 20, 50)
    r: float | None = None  # R = r I (1e-5)
    # MIQP velocity bounds, base [m/s, m/s, rad/s] (6, 3, 14) and limbs (20); see the file
    base_v_max: tuple[float, float, float] | None = None
    limb_v_max: float | None = None
    forces: ForceBounds | None = None
    nominal_base: tuple[float, float, float] | None = None  # (0, 0.82, 0)
    nominal_leg_extension: float | None = None  # (0.82)
    nominal_arm: tuple[float, float] | None = None  # rotation [rad], extension [m] (0.2, 0.7)


def _set(joints: dict, names, key: str, values, index: int | None = None) -> None:
    """Joint tables ``names`` get ``values`` (one per joint, or one for all) under ``key``."""
    if values is None:
        return
    values = list(values) if isinstance(values, (tuple, list)) else [values] * len(names)
    for name, v in zip(names, values, strict=True):
        if index is None:
            joints[name][key] = v
        else:
            joints[name][key] = [*joints[name][key][:index], v, *joints[name][key][index + 1:]]


def humanoid(config: HumanoidConfig = HumanoidConfig()) -> ContactModel:
    """The planar humanoid as a :class:`ContactModel`, nominal standing posture as ``x_star``."""
    path = model_path("humanoid")
    data = read(path)
    c, joints = config, data["joints"]
    limbs = [f"{m}_{p}" for m in LIMBS for p in ("rotation", "extension")]
    leg_rot = [f"{m}_rotation" for m in LEGS]
    if c.urdf is not None:
        data["urdf"] = str(urdf_path(c.urdf))
    for key in ("contacts", "dt", "horizon"):
        if getattr(c, key) is not None:
            data[key] = getattr(c, key)
    if not c.base_limits:
        _set(joints, BASE, "limits", False)
    _set(joints, BASE, "Q", c.base_q_weight, 0)
    _set(joints, [j for j in limbs if j not in leg_rot], "Q", c.limb_q_weight, 0)
    _set(joints, leg_rot, "Q", c.leg_rotation_weight, 0)
    _set(joints, limbs, "Q", c.v_weight, 1)
    _set(joints, BASE, "Q", c.base_v_weight, 1)
    _set(joints, BASE, "v_max", c.base_v_max)
    _set(joints, limbs, "v_max", c.limb_v_max)
    _set(joints, BASE, "q_star", c.nominal_base)
    _set(joints, [f"{m}_extension" for m in LEGS], "q_star", c.nominal_leg_extension)
    for arm in ARMS:
        _set(joints, [f"{arm}_rotation", f"{arm}_extension"], "q_star", c.nominal_arm)
    if c.r is not None:
        for u in data["inputs"]:
            u["R"] = c.r
    if c.forces is not None:
        data["forces"] = asdict(c.forces)
    return build(data, path, config)
