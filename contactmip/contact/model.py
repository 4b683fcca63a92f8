"""A contact model: a planar mechanism, its environment, limits and the bounds the MIQP uses.

Models know nothing of optimisation: :meth:`ContactModel.lcs` linearises them into one
time-step :class:`~contactmip.contact.lcs.LCS`, which is what the simulator, the horizon rows
and the LQR read. Constructors with the original's parameters live in ``contact.models``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputLimitError, InvalidStateError, PenetrationError, StateBoundsError
from .robot import Robot, Surface

# m or rad: how far past a joint limit a given state may be (the plant's LCP solves put a joint
# at its limit to rounding; a DAgger state 5e-7 m past an arm's stop had ended a whole run)
LIMIT_TOL = 1e-6


@dataclass(frozen=True)
class ContactPair:
    """A named point of the robot against a surface of the environment."""

    point: str
    surface: Surface

    @property
    def name(self) -> str:
        return f"{self.point}-{self.surface.name}"


@dataclass(frozen=True)
class ForceBounds:
    """Upper bounds of the force variables of one step, all forces in units of total weight.

    Defaults are LCPSim.jl's: contact normal force and friction weights <= 100 (x weight), the
    sliding-speed multiplier lambda <= 100 m/s, joint-limit forces <= 200 (x weight). The friction
    weights are further capped at mu * normal_max, which the cone row implies.
    """

    normal: float = 100.0
    speed: float = 100.0
    joint: float = 200.0


@dataclass
class ContactModel:
    """Mechanism + environment + limits.

    ``limited`` are the joints whose position limits are complementarity pairs (thesis 5.2.1);
    ``v_max`` bounds every velocity in the MIQP (see each model's config for its origin).
    ``B`` maps the inputs to generalised forces; ``u_lo/u_hi`` are the effort limits.
    """

    name: str
    robot: Robot
    contacts: list[ContactPair]
    limited: np.ndarray
    B: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    v_max: np.ndarray
    x_star: np.ndarray
    u_star: np.ndarray
    dt: float
    horizon: int
    Q: np.ndarray
    R: np.ndarray
    input_names: list[str]
    forces: ForceBounds = field(default_factory=ForceBounds)
    lqr_contacts: tuple[str, ...] = ()
    penetration_tol: float = 1e-3  # m; a given state deeper than this is rejected
    bias: str = "explicit"  # where the LCS takes the bias term, see contact.lcs
    tilt: int | None = None  # index in q of the body's tilt (DAgger ends a rollout past pi/4)
    mirror: bool = False  # the dynamics are symmetric under (x, u) -> (-x, -u) (thesis 5.4.1)
    config: object = None
    parameters: dict = field(default_factory=dict)  # name -> contact.params.Parameter (5.5)

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def nx(self) -> int:
        return 2 * self.robot.n

    @property
    def nu(self) -> int:
        return self.B.shape[1]

    @property
    def q_lo(self) -> np.ndarray:
        return np.array(self.robot.model.lowerPositionLimit)

    @property
    def q_hi(self) -> np.ndarray:
        return np.array(self.robot.model.upperPositionLimit)

    @property
    def state_names(self) -> list[str]:
        j = self.robot.joint_names
        return [f"q[{n}]" for n in j] + [f"v[{n}]" for n in j]

    def lcs(self, x_lin, dt: float | None = None):
        """The time-step LCS linearised at ``x_lin`` (thesis eqs. 5.1-5.3)."""
        from .lcs import linearize
        return linearize(self, self.check_state(x_lin), self.dt if dt is None else dt, self.bias)

    # -- checks ---------------------------------------------------------------------------
    def check_state(self, x) -> np.ndarray:
        """A finite state of the right size, with the limited joints within limits (to
        :data:`LIMIT_TOL`).

        Limits of joints without limit pairs (the cart-pole's) only bound the MIQP variables."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != self.nx:
            raise InvalidStateError(f"{self.name}: state has {x.size} entries, expected {self.nx}")
        if not np.isfinite(x).all():
            bad = [self.state_names[i] for i in np.flatnonzero(~np.isfinite(x))]
            raise InvalidStateError(f"{self.name}: state is not finite in {bad}")
        j = self.limited
        q = x[: self.n]
        out = (q[j] < self.q_lo[j] - LIMIT_TOL) | (q[j] > self.q_hi[j] + LIMIT_TOL)
        if out.any():
            i = int(j[np.flatnonzero(out)[0]])
            raise StateBoundsError(f"{self.name}: {self.state_names[i]} = {q[i]:.6g} outside "
                                   f"[{self.q_lo[i]:.6g}, {self.q_hi[i]:.6g}]")
        return x

    def clamp_to_limits(self, x, slack: float) -> np.ndarray:
        """``x`` with each limited joint that is at most ``slack`` (m or rad) past a limit put
        on it (a soft-limit plant's reading); a state further out is left for
        :meth:`check_state` to refuse."""
        x = np.array(x, dtype=float).reshape(-1)
        j = self.limited
        q = x[j]
        near_lo = (q < self.q_lo[j]) & (q >= self.q_lo[j] - slack)
        near_hi = (q > self.q_hi[j]) & (q <= self.q_hi[j] + slack)
        x[j] = np.where(near_lo, self.q_lo[j], np.where(near_hi, self.q_hi[j], q))
        return x

    def check_input(self, u) -> np.ndarray:
        """A finite input within the effort limits (to 1e-9 relative)."""
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.size != self.nu:
            raise InvalidStateError(f"{self.name}: input has {u.size} entries, expected {self.nu}")
        if not np.isfinite(u).all():
            raise InvalidStateError(f"{self.name}: input is not finite: {u}")
        slack = 1e-9 * (1 + np.abs(self.u_hi - self.u_lo))
        out = (u < self.u_lo - slack) | (u > self.u_hi + slack)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise InputLimitError(f"{self.name}: input {self.input_names[i]} = {u[i]:.6g} beyond "
                                  f"its limits [{self.u_lo[i]:.6g}, {self.u_hi[i]:.6g}]")
        return u

    def clip_input(self, u) -> np.ndarray:
        return np.clip(np.asarray(u, dtype=float), self.u_lo, self.u_hi)

    def gaps(self, x) -> np.ndarray:
        """Exact signed distance of each contact point to its surface (> 0 is free space)."""
        q = np.asarray(x, dtype=float)[: self.n]
        p = self.robot.point_positions(q, [c.point for c in self.contacts])
        pts = np.array([c.surface.point for c in self.contacts]).reshape(-1, 2)
        nrm = np.array([c.surface.normal for c in self.contacts]).reshape(-1, 2)
        return np.einsum("ij,ij->i", p - pts, nrm)

    def check_penetration(self, x) -> None:
        g = self.gaps(x)
        if (g < -self.penetration_tol).any():
            i = int(np.argmin(g))
            raise PenetrationError(f"{self.name}: contact {self.contacts[i].name} penetrates by "
                                   f"{-g[i]:.4g} m (tolerance {self.penetration_tol:g} m)")

    def energy(self, x) -> float:
        x = np.asarray(x, dtype=float)
        return self.robot.energy(x[: self.n], x[self.n:])
