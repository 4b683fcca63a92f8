"""Environment parameters of a contact model (thesis 5.5, "parameterized templates").

A parameter is a named number that moves some of the model's surfaces: a model file declares
it as ``[parameters.NAME]`` with ``surfaces`` (the surfaces it moves) and ``range`` (the values
training draws from, 5.5: wall distance 0.5 to 2.0 m). Its value is the distance of those
surfaces from the world origin along their normals (``-n . p``), the same for each of them; the
model file's surfaces give its nominal value. :func:`at` gives the model with the surfaces
moved to another value (normals and friction unchanged), which the LCS, the MIQP rows and the
simulators then read like any other model; :func:`values` reads a model's current values.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .model import ContactModel, ContactPair
from .robot import Surface


@dataclass(frozen=True)
class Parameter:
    """A declared environment parameter: its name, the surfaces it places and its range."""

    name: str
    surfaces: tuple[str, ...]
    low: float
    high: float
    nominal: float  # the value of the model file's surfaces

    def to_dict(self) -> dict:
        return {"surfaces": list(self.surfaces), "range": [self.low, self.high],
                "nominal": self.nominal}


def distance(s: Surface) -> float:
    """The distance of a surface's line from the origin on its free side, ``-n . p``."""
    return float(-s.normal @ s.point)


def parameter(cm: ContactModel, name: str) -> Parameter:
    """The declared parameter ``name`` of ``cm``, or a ParameterError naming the ones it has."""
    p = cm.parameters.get(name)
    if p is None:
        have = ", ".join(cm.parameters) or "none"
        raise ParameterError(f"{cm.name} has no environment parameter {name!r} (its "
                             f"parameters: {have})")
    return p


def values(cm: ContactModel) -> dict[str, float]:
    """``{name: value}`` of every declared parameter of ``cm``, read from its surfaces."""
    surf = {c.surface.name: c.surface for c in cm.contacts}
    return {n: distance(surf[p.surfaces[0]]) for n, p in cm.parameters.items()}


def check_value(cm: ContactModel, name: str, value) -> float:
    """A finite value > 0 of the parameter ``name`` (values outside its training range are
    allowed: they are the untrained environments of an evaluation)."""
    parameter(cm, name)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value <= 0:
        raise ParameterError(f"{cm.name}: {name} must be a finite number > 0, not {value!r}")
    return float(value)


def at(cm: ContactModel, **values_) -> ContactModel:
    """``cm`` with each named parameter set to its value (module doc); ``cm`` is unchanged."""
    surf = {c.surface.name: c.surface for c in cm.contacts}
    surf = {**cm.robot.surfaces, **surf}
    for name, v in values_.items():
        v = check_value(cm, name, v)
        for s in parameter(cm, name).surfaces:
            old = surf[s]
            surf[s] = dataclasses.replace(old, point=old.point - (v - distance(old)) * old.normal)
    robot = copy.copy(cm.robot)  # shares the mechanism; only the environment differs
    robot.surfaces = {k: surf[k] for k in cm.robot.surfaces}
    out = dataclasses.replace(cm, robot=robot, contacts=[ContactPair(c.point, surf[c.surface.name])
                                                         for c in cm.contacts])
    gaps = out.gaps(out.x_star)
    if (gaps < -out.penetration_tol).any():
        i = int(np.argmin(gaps))
        raise ParameterError(f"{cm.name}: {values_} puts contact {out.contacts[i].name} of the "
                             f"nominal posture {-gaps[i]:.4g} m inside its surface")
    return out
