"""The Gymnasium environments: the checker passes, episodes repeat per seed, the vector env equals
N single envs (Gymnasium's own SyncVectorEnv of them), bad settings raise."""
import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import SyncVectorEnv

import quadnav
import quadnav.gym
from quadnav.gym import OBS_LAYOUT, NavEnv, VecNavEnv


@pytest.mark.parametrize("action", ["rpm", "ctbr", "velocity", "mpc_residual"])
def test_the_gymnasium_checker_passes(action):
    check_env(NavEnv("corridor", action=action), skip_render_check=True)


def test_registered_ids_make_envs():
    env = gymnasium.make("quadnav/Corridor-v0")
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    check_env(env.unwrapped, skip_render_check=True)
    for env_id in quadnav.gym.ENV_IDS:
        assert env_id in gymnasium.registry
    vec = gymnasium.make_vec("quadnav/Figure8-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, VecNavEnv) and vec.num_envs == 3


def test_an_episode_ends_on_collision_with_its_penalty():
    env = NavEnv("corridor")
    env.reset(seed=1)
    for _ in range(500):
        obs, reward, terminated, truncated, info = env.step(np.array([1, -1, -1, 1], dtype=np.float32))
        if terminated:
            break
    assert terminated and not truncated
    assert info["outcome"] in ("collision", "diverged")
    assert env.reward_terms()["collision"] == -10.0
    with pytest.raises(quadnav.QuadnavError, match="call reset"):
        env.step(np.zeros(4, dtype=np.float32))


def test_the_mpc_residual_reaches_the_goal_and_the_reward_adds_up():
    env = NavEnv("corridor", action="mpc_residual", reward={"tracking": 0.0})
    env.reset(seed=3)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.zeros(4))
        total += reward
        if terminated or truncated:
            break
    assert info["outcome"] == "reached goal"
    # progress (start to goal, less what is left) + the goal bonus
    assert abs(total - (11.0 - info["goal_distance_m"] + 10.0)) < 1e-6
    goal = OBS_LAYOUT["goal_offset"]
    assert np.linalg.norm(obs[goal[0]:goal[1]]) < 0.2


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    def roll(seed, env):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        rng = np.random.default_rng(0)
        for _ in range(50):
            obs, r, te, tr, _ = env.step(rng.uniform(-0.3, 0.3, 4).astype(np.float32))
            out.append(obs)
            if te or tr:
                break
        return np.array(out)
    env = NavEnv("crowd")
    a, b, c = roll(5, env), roll(5, env), roll(6, env)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_the_vector_env_equals_n_single_envs_in_a_sync_vector_env():
    n, kwargs = 4, dict(action="rpm")
    vec = VecNavEnv("corridor", num_envs=n, **kwargs)
    ref = SyncVectorEnv([lambda: NavEnv("corridor", **kwargs) for _ in range(n)])
    o1, _ = vec.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(300):
        a = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        s1, s2 = vec.step(a), ref.step(a)
        for x, y in zip(s1[:4], s2[:4]):
            assert np.array_equal(x, y)
        ends += int(s1[2].sum() + s1[3].sum())
    assert ends >= n, "the test needs autoresets"
    assert vec.episode_seeds() == [e.unwrapped.episode_seed for e in ref.envs]


def test_the_vector_env_writes_one_buffer_and_accepts_seed_lists():
    vec = VecNavEnv("figure8", num_envs=2, copy=False)
    obs, _ = vec.reset(seed=[3, None])
    obs2, *_ = vec.step(np.zeros((2, 4), dtype=np.float32))
    assert obs2 is obs
    with pytest.raises(quadnav.QuadnavError, match="shape"):
        vec.step(np.zeros((3, 4), dtype=np.float32))


def test_bad_settings_raise():
    with pytest.raises(quadnav.QuadnavError, match="unknown action"):
        NavEnv("corridor", action="thrust")
    with pytest.raises(quadnav.QuadnavError, match="control_hz"):
        NavEnv("corridor", control_hz=50.0)
    with pytest.raises(quadnav.QuadnavError, match="unknown setting"):
        NavEnv("corridor", max_sped=2.0)
    with pytest.raises(quadnav.QuadnavError, match="reward"):
        NavEnv("corridor", reward={"progres": 1.0})
    with pytest.raises(quadnav.QuadnavError, match="num_envs"):
        VecNavEnv("corridor", num_envs=0)
    env = NavEnv("corridor")
    env.reset(seed=0)
    with pytest.raises(quadnav.QuadnavError, match="4 numbers"):
        env.step(np.zeros(3, dtype=np.float32))
