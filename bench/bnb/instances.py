"""Benchmark instances built here until the project's own cart-pole MIQP exists: the cart-pole
between two soft walls of Marcucci & Tedrake (2021), linearised about upright, as a hybrid MPC
MIQP (running cost x'Qx + u'Ru, terminal LQR cost-to-go, one complementarity pair per wall and
step written with big-M), and random tiny MIQPs."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from contactmip.mip import Model


@dataclass(frozen=True)
class CartPole:
    """Cart-pole with soft walls at +-d acting on the pole tip (stiffness k)."""

    mc: float = 1.0
    mp: float = 1.0
    l: float = 1.0
    g: float = 10.0
    d: float = 0.5
    k: float = 100.0
    h: float = 0.05
    x_max: tuple = (0.6, np.pi / 8, 2.0, 2.0)  # cart, angle, velocities
    u_max: float = 10.0

    def discrete(self):
        """x+ = A x + B u + C lam; tip position = E x (lam: right wall, left wall)."""
        mc, mp, l, g = self.mc, self.mp, self.l, self.g
        Ac = np.zeros((4, 4))
        Ac[0, 2] = Ac[1, 3] = 1.0
        Ac[2, 1] = g * mp / mc
        Ac[3, 1] = g * (mc + mp) / (l * mc)
        Bc = np.array([0.0, 0.0, 1.0 / mc, 1.0 / (l * mc)])
        Cc = np.zeros((4, 2))
        Cc[3] = np.array([1.0, -1.0]) / (l * mp)
        A = np.eye(4) + self.h * Ac
        return A, self.h * Bc[:, None], self.h * Cc, np.array([1.0, -self.l, 0.0, 0.0])

    def lqr(self, Q, R):
        A, B, _, _ = self.discrete()
        return sla.solve_discrete_are(A, B, Q, R)


def cartpole_mpc(x0, N: int = 20, sys: CartPole = CartPole(), Q=None, R=1.0):
    """The N-step MIQP; returns (model, vars dict). 4(N+1) + N + 4N columns, 2N binaries.
    ``x0=None`` leaves the initial state free in its box (big-M valid for every x0, for a
    Session that fixes it per solve)."""
    A, B, C, E = sys.discrete()
    Q = np.eye(4) if Q is None else Q
    S = sys.lqr(Q, np.array([[R]]))
    m = Model(f"cartpole-N{N}", problem_class="contact")
    xm = np.asarray(sys.x_max)
    x = m.add_vars((N + 1, 4), lb=-xm, ub=xm, name="x")
    if x0 is not None:
        m.set_bounds(x[0], lb=x0, ub=x0)
    u = m.add_vars((N, 1), lb=-sys.u_max, ub=sys.u_max, name="u")
    lam_max = sys.k * (sys.x_max[0] + sys.l * sys.x_max[1] - sys.d)
    lam = m.add_vars((N, 2), lb=0.0, ub=lam_max, name="lam")
    z = m.add_vars((N, 2), kind="binary", name="z")
    for t in range(N):
        m.add(x[t + 1] == A @ x[t] + B @ u[t] + C @ lam[t], f"dyn{t}")
        gap = lam[t] / sys.k + sys.d + np.vstack([-E, E]) @ x[t]  # d -+ tip position
        m.add(gap >= 0.0, f"gap{t}")
        m.implies(z[t], lam[t] <= 0.0, when=1, name=f"off{t}")
        m.implies(z[t], gap <= 0.0, when=0, name=f"on{t}")
    for t in range(1, N):
        m.add_cost_quadform(x[t], Q)
    m.add_cost_quadform(x[N], S)
    m.add_cost_squares(u, R)
    return m, {"x": x, "u": u, "lam": lam, "z": z}


def cartpole_states(count: int, seed: int = 0, sys: CartPole = CartPole()) -> np.ndarray:
    """Initial states that push the pole into a wall: random angle and velocities."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, (count, 4)) * np.asarray(sys.x_max) * np.array([0.6, 0.6, 0.8, 0.8])
    return x0


def random_miqp(rng, nx=4, nz=6, with_zero_cost=True):
    """A tiny MIQP with a known feasible point: cost on x only (binaries zero-cost, so the
    node bound uses the boxed Z columns), rows G[x; z] <= h and z_i = 1 => a_i.x <= c_i."""
    x0 = rng.uniform(-1, 1, nx)
    z0 = rng.integers(0, 2, nz).astype(float)
    G = rng.normal(size=(3, nx + nz))
    h = G @ np.concatenate([x0, z0]) + rng.uniform(0.0, 0.5, 3)
    a = rng.normal(size=(nz, nx))
    c = np.where(z0 > 0, a @ x0 + rng.uniform(0, 0.3, nz), rng.normal(size=nz))
    L = rng.normal(size=(nx, nx)) + 0.5 * np.eye(nx)
    d = rng.normal(size=nx)
    qz = rng.normal(size=nz) if with_zero_cost else np.zeros(nz)
    m = Model("random")
    x = m.add_vars(nx, lb=-2.0, ub=2.0, name="x")
    z = m.add_vars(nz, kind="binary", name="z")
    from contactmip.mip import vstack
    m.add(G @ vstack([x, z]) <= h, "G")
    m.implies(z, a @ x <= c, name="imp")
    m.add_cost_squares(L @ x + d)
    m.add_cost_linear(qz @ z)
    return m, x, z
