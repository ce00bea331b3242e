"""The window task's native vector environments (WindowVectorEnv, Window3dVectorEnv):
sub-environment i flies the episodes of a single WindowEnv seeded with seed + i,
autoresets included; gymnasium.make_vec builds them; bad actions, seeds and options are
refused before any environment moves; the stable-baselines3 adapter speaks its protocol."""

import gymnasium as gym
import numpy as np
import pytest

import ornithopter as o  # noqa: F401  (registers the environments)
from ornithopter.envs import ResetNeeded, SB3VecEnv, Window3dVectorEnv, WindowEnv, WindowVectorEnv


def _action(n, three_d, heading_deg=0.0):
    a = np.zeros((n, 2 if three_d else 1), np.float32)
    a[:, 0] = heading_deg
    if three_d:
        a[:, 1] = 85.0
    return a


def _single_run(three_d, seed, steps, action):
    """Observations and outcomes of one WindowEnv over `steps` steps, reset on each end."""
    e = WindowEnv(three_d)
    ob, _ = e.reset(seed=seed)
    obs, outcomes = [ob], []
    for _ in range(steps):
        ob, _, term, trunc, info = e.step(action)
        obs.append(ob)
        if term or trunc:
            outcomes.append(info["outcome"])
            ob, _ = e.reset()
            obs.append(ob)
    return obs, outcomes


@pytest.mark.parametrize("three_d", [False, True])
def test_sub_environments_fly_the_single_environments_episodes(three_d):
    n, steps = 3, 90
    v = Window3dVectorEnv(n) if three_d else WindowVectorEnv(n)
    assert v.three_d == three_d
    a = _action(n, three_d, heading_deg=5.0)
    obs, info = v.reset(seed=21)
    assert obs.shape == (n, 9 if three_d else 6) and obs.dtype == np.float32
    assert info["position_m"].shape == (n, 3 if three_d else 2)
    runs = [[obs[i].copy()] for i in range(n)]
    ends = [[] for _ in range(n)]
    for _ in range(steps):
        obs, rew, term, trunc, info = v.step(a)
        assert rew.shape == (n,) and term.dtype == bool
        for i in range(n):
            if term[i] or trunc[i]:
                assert info["_final_obs"][i]
                runs[i].append(info["final_obs"][i])
                ends[i].append(info["final_info"]["outcome"][i])
                assert rew[i] == (1.0 if ends[i][-1] == "success" else (0.0 if trunc[i] else -1.0))
            runs[i].append(obs[i].copy())
    assert sum(len(e) for e in ends) > 0, "no episode ended: the test would not check autoreset"
    for i in range(n):
        want_obs, want_ends = _single_run(three_d, 21 + i, steps, a[i])
        assert ends[i] == want_ends
        assert len(runs[i]) == len(want_obs)
        for got, want in zip(runs[i], want_obs):
            np.testing.assert_array_equal(got, want)


def test_a_list_of_seeds_gives_each_sub_environment_its_own():
    v = WindowVectorEnv(2)
    a, _ = v.reset(seed=[7, 3])
    b, _ = WindowVectorEnv(2).reset(seed=[7, 3])
    np.testing.assert_array_equal(a, b)
    c, _ = WindowVectorEnv(2).reset(seed=3)  # env 0 seeded 3
    np.testing.assert_array_equal(a[1], c[0])
    with pytest.raises(TypeError, match="a list of 2 ints"):
        v.reset(seed=[1, 2, 3])
    with pytest.raises(TypeError, match="a list of 2 ints"):
        v.reset(seed="1")


@pytest.mark.parametrize("env_id, three_d", [("ornithopter/Window-v0", False), ("ornithopter/Window3d-v0", True)])
def test_gym_make_vec_uses_the_native_vector_env(env_id, three_d):
    v = gym.make_vec(env_id, num_envs=5, vectorization_mode="vector_entry_point")
    assert isinstance(v.unwrapped, WindowVectorEnv) and v.unwrapped.three_d == three_d
    obs, _ = v.reset(seed=0)
    assert obs.shape == (5, v.single_observation_space.shape[0])
    assert v.action_space.shape == (5, 2 if three_d else 1)
    obs, *_ = v.step(v.action_space.sample() * 0 + _action(5, three_d))
    assert np.all(np.isfinite(obs))


def test_bad_actions_are_refused_before_any_environment_moves():
    v = Window3dVectorEnv(3)
    with pytest.raises(ResetNeeded, match=r"before reset\(\)"):
        v.step(_action(3, True))
    obs0, _ = v.reset(seed=4)
    pos0 = v._task.positions_m
    for bad, err, match in [
        (np.full((3, 2), np.nan), ValueError, r"actions\[0\]"),
        (np.array([[0, 85], [0, 85], [0, 101]], float), ValueError, r"actions\[2\].*duty_pct"),
        (np.array([[0, 85], [500, 85], [0, 85]], float), ValueError, r"actions\[1\].*heading_command_deg"),
        (np.zeros((3, 1)), ValueError, "actions"),
        (np.zeros((2, 2)), ValueError, "actions"),
        (np.array([["a", "b"]] * 3), TypeError, "actions"),
    ]:
        with pytest.raises(err, match=match):
            v.step(bad)
    np.testing.assert_array_equal(v._task.positions_m, pos0)
    with pytest.raises(ValueError, match="options"):
        v.reset(options={"nosie": False})
    with pytest.raises(ValueError, match="num_envs"):
        WindowVectorEnv(0)
    with pytest.raises(TypeError, match="overrides"):
        WindowVectorEnv(2, overrides="camera.latency_s=0.2")
    with pytest.raises(ValueError, match="render_mode"):
        WindowVectorEnv(2, render_mode="human")


def test_noise_off_flies_the_nominal_launches():
    v = WindowVectorEnv(2)
    a, _ = v.reset(seed=9, options={"noise": False})
    e = WindowEnv()
    b, _ = e.reset(seed=9, options={"noise": False})
    np.testing.assert_array_equal(a[0], b)


def test_sb3_adapter_speaks_the_protocol_for_the_window_task():
    venv = SB3VecEnv(Window3dVectorEnv(2))
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (2, 9)
    ended = False
    for _ in range(200):
        obs, rew, dones, infos = venv.step(_action(2, True))
        if dones.any():
            i = int(np.flatnonzero(dones)[0])
            assert infos[i]["terminal_observation"].shape == (9,)
            ended = True
            break
    assert ended and rew.dtype == np.float32
