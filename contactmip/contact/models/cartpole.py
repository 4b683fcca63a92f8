"""Cart-pole between two walls (thesis 5.2.1, Fig. 5-2): 4 states, 1 input, 7 contact modes.

State ``[x, theta, xdot, thetadot]`` with theta = 0 upright; the only contacts are the pole tip
against the two walls (x = -+1.5, mu = 0.5); the cart force is the input (|u| <= 20 N).
Parameters are those of LearningMPC.jl's cart-pole with walls, in the shipped model file
``contactmip/data/models/cartpole.toml`` (which cites each number) and ``cartpole.urdf``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from ..errors import ModelFileError
from ..model import ContactModel, ForceBounds
from ..robot import urdf_path
from ..spec import build, model_path, read


@dataclass(frozen=True)
class CartPoleConfig:
    """Changes to the shipped model file; ``None`` keeps the file's value (the original code's
    numbers); :meth:`thesis` gives the thesis-text cost."""

    urdf: str | None = None  # a URDF in contactmip/data/urdf instead of cartpole.urdf
    dt: float | None = None  # s, MPC step (original 0.025)
    horizon: int | None = None  # MPC horizon N (original 20)
    Q: tuple[float, ...] | None = None  # diagonal (x, theta, xdot, thetadot); code (10, 100, 1, 10)
    R: tuple[float, ...] | None = None  # (0.1,)
    v_max: tuple[float, float] | None = None  # MIQP velocity bounds [m/s, rad/s], (20, 25)
    forces: ForceBounds | None = None
    mu: float | None = None  # friction of both walls (0.5)

    @classmethod
    def thesis(cls, **kw) -> "CartPoleConfig":
        """The cost printed in the thesis, Q = diag(10, 100, 0.1, 0.1)."""
        return replace(cls(**kw), Q=(10.0, 100.0, 0.1, 0.1))

    @classmethod
    def frictionless(cls, **kw) -> "CartPoleConfig":
        """Frictionless walls: one complementarity pair per wall and step (40 binaries at N =
        20), the hybrid-MPC benchmark variant small enough for Gurobi's size-limited licence."""
        return replace(cls(**kw), mu=0.0)


JOINTS = ("cart_slide", "pole_pivot")


def cartpole(config: CartPoleConfig = CartPoleConfig()) -> ContactModel:
    """The cart-pole with walls as a :class:`ContactModel` (no joint-limit pairs: 7 modes)."""
    path = model_path("cartpole")
    data = read(path)
    c = config
    if c.urdf is not None:
        data["urdf"] = str(urdf_path(c.urdf))
    for key in ("dt", "horizon"):
        if getattr(c, key) is not None:
            data[key] = getattr(c, key)
    if c.Q is not None:  # the diagonal as a list: a wrong size is the file's Q error
        data["Q"] = list(c.Q)
        for j in JOINTS:
            data["joints"][j].pop("Q", None)
    if c.R is not None:
        data["R"] = list(c.R)
        for u in data["inputs"]:
            u.pop("R", None)
    if c.v_max is not None:
        if len(c.v_max) != len(JOINTS):
            raise ModelFileError(path, "joints.*.v_max", f"CartPoleConfig.v_max needs one bound "
                                                         f"per joint {JOINTS}, not {c.v_max!r}")
        for j, v in zip(JOINTS, c.v_max):
            data["joints"][j]["v_max"] = v
    if c.forces is not None:
        data["forces"] = asdict(c.forces)
    if c.mu is not None:
        for s in data["surfaces"].values():
            s["mu"] = c.mu
    return build(data, path, config)
