"""LQR baselines, the Gymnasium-style environment and the simulate command."""
import json

import numpy as np
import pytest

from contactmip.contact import ContactEnv, InputLimitError, Simulator, cartpole, humanoid, lqr
from contactmip.contact.lqr import linearize_continuous, zoh


def test_cartpole_lqr_solves_the_riccati_equation_and_stabilises():
    cm = cartpole()
    L = lqr(cm)  # dt = 0.025, the MPC step: S is the terminal cost-to-go
    A, B, _ = linearize_continuous(cm, np.zeros(4), np.zeros(1))
    Ad, Bd = zoh(A, B, cm.dt)
    S, K, Q, R = L.S, L.K, cm.Q, cm.R
    riccati = Ad.T @ S @ Ad - S - Ad.T @ S @ Bd @ np.linalg.solve(R + Bd.T @ S @ Bd, Bd.T @ S @ Ad) + Q
    assert np.abs(riccati).max() < 1e-8 * np.abs(S).max()
    assert np.linalg.eigvalsh(S).min() > 0
    assert np.abs(np.linalg.eigvals(Ad - Bd @ K)).max() < 1
    # ZOH against a fine Euler integration of the same linear system
    E = np.eye(4)
    for _ in range(1000):
        E = E + (cm.dt / 1000) * A @ E
    np.testing.assert_allclose(Ad, E, atol=1e-4)


def test_cartpole_lqr_recovers_in_the_contact_plant():
    cm = cartpole()
    traj = Simulator(cm, dt=0.01).rollout(np.array([0.1, 0.05, 0.5, -0.3]), lqr(cm, dt=0.01), 400)
    assert np.abs(traj.x[-1]).max() < 1e-2
    assert traj.normal_forces().max() == 0  # small push: no wall contact


def nullspace_push(hm, index, speed):
    """A velocity with the feet at rest: the foot Jacobian's nullspace component along ``index``."""
    n = hm.n
    Jc = hm.robot.point_jacobians(hm.x_star[:n], ["l_foot", "r_foot"]).reshape(-1, n)
    P = np.eye(n) - np.linalg.pinv(Jc) @ Jc
    x0 = hm.x_star.copy()
    x0[n:] = P[:, index] / P[index, index] * speed
    return x0


@pytest.mark.parametrize("index, speed", [(0, 0.05), (0, -0.05), (2, 0.05)])
def test_humanoid_lqr_returns_to_nominal_after_a_small_push(index, speed):
    hm = humanoid()
    x0 = nullspace_push(hm, index, speed)
    traj = Simulator(hm, dt=0.01).rollout(x0, lqr(hm), 400)
    err = np.abs(traj.x - hm.x_star).max(1)
    assert err[-1] < 2e-3 and err[-1] < 0.5 * err.max()
    assert traj.normal_forces()[:, 1:3].min() > 0  # both feet stay on the floor


def test_humanoid_naive_lqr_is_not_the_nullspace_one():
    hm = humanoid()
    L = lqr(hm)
    n = hm.n
    Jc = hm.robot.point_jacobians(hm.x_star[:n], ["l_foot", "r_foot"]).reshape(-1, n)
    # the gain ignores state changes that move the feet (they are not in the design's space)
    moves_feet = np.concatenate([np.linalg.pinv(Jc) @ np.array([1.0, 0, 0, 0]), np.zeros(n)])
    assert np.abs(L.K @ moves_feet).max() < 1e-8 * np.abs(L.K).max()
    assert np.abs(L.K[:3]).max() == 0  # no base inputs
    assert np.all(L(hm.x_star) == L.u_star)


def test_env_reset_step_api():
    cm = cartpole()
    env = ContactEnv(cm, dt=0.01, seconds=0.1, init_sigma=0.5)
    obs, info = env.reset(seed=3)
    obs2, _ = ContactEnv(cm, dt=0.01, seconds=0.1, init_sigma=0.5).reset(seed=3)
    np.testing.assert_array_equal(obs, obs2)
    assert env.action_space.shape == (1,) and env.observation_space.shape == (4,)
    steps, truncated = 0, False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(np.array([1.0]))
        assert reward < 0 and not terminated
        steps += 1
    assert steps == 10
    with pytest.raises(InputLimitError):
        env.step(np.array([50.0]))
    clip = ContactEnv(cm, dt=0.01, clip_inputs=True)
    clip.reset(options={"x0": np.zeros(4)})
    assert clip.step(np.array([50.0]))[4]["clipped"]


def test_simulate_command_writes_gif_plot_and_data(tmp_path):
    from contactmip.app.cli import main

    code = main(["simulate", "--model", "cartpole", "--v0", "4", "2", "--seconds", "0.6",
                 "--fps", "10", "--out", str(tmp_path)])
    assert code == 0
    for ext in ("gif", "png", "npz", "json"):
        assert (tmp_path / f"simulate_cartpole.{ext}").stat().st_size > 0
    summary = json.loads((tmp_path / "simulate_cartpole.json").read_text())
    assert summary["peak_normal_force_N"]["pole_tip-right_wall"] > 10  # it hits the wall
    assert summary["check"]["ok"] and max(c["value"] for c in summary["check"]["checks"]) < 1e-9
