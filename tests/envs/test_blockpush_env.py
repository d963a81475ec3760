import gymnasium as gym
import numpy as np
import pytest

import cbet_pipeline.envs  # noqa: F401  (registers the environment)
from cbet_pipeline.envs.blockpush.env import ENV_ID as BLOCKPUSH_ENV_ID
from cbet_pipeline.envs.blockpush.env import BlockPushMultimodalEnv, blocks_in_targets, goal_score

TARGETS = [[0.3, 0.2, 0.0], [0.5, 0.2, 0.0]]


@pytest.fixture
def env():
    env = BlockPushMultimodalEnv(camera_size=48)
    yield env
    env.close()


def test_registered_with_gymnasium_and_spaces_hold():
    env = gym.make(BLOCKPUSH_ENV_ID)
    obs, info = env.reset(seed=3)
    assert obs.shape == (16,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert set(info) >= {"score", "block_target", "success"}
    obs2, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs2)
    env.close()


def test_reset_layout_follows_the_task_definition(env):
    for seed in range(50):
        obs, _ = env.reset(seed=seed)
        assert np.linalg.norm(obs[0:2] - obs[3:5]) >= 0.10
        assert np.linalg.norm(obs[10:12] - obs[13:15]) >= 0.12
        assert abs(obs[1] + 0.2) < 0.05 and abs(obs[4] + 0.2) < 0.05
        assert abs(obs[11] - 0.2) < 0.05 and abs(obs[14] - 0.2) < 0.05
        assert np.linalg.norm(obs[6:8] - [0.3, -0.4]) < 0.03


def test_same_seed_same_episode(env):
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    c, _ = env.reset(seed=12)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_a_push_moves_a_block(env):
    obs, _ = env.reset(
        options={
            "block_poses": [[0.3, -0.2, 0.0], [0.5, -0.2, 0.0]],
            "target_poses": TARGETS,
            "effector_xy": [0.3, -0.3],
        }
    )
    start = obs[0:2].copy()
    for _ in range(15):  # push straight up (+y) into block0 from behind
        obs, *_ = env.step([0.0, 0.02])
    moved = obs[0:2] - start
    assert moved[1] > 0.1, moved
    assert abs(moved[0]) < 0.03
    np.testing.assert_allclose(obs[3:5], [0.5, -0.2], atol=1e-3)  # the other block stayed


def test_actions_are_clipped(env):
    obs, _ = env.reset(seed=0)
    before = obs[8:10].copy()
    obs, *_ = env.step([1.0, -1.0])
    np.testing.assert_allclose(obs[8:10] - before, [0.03, -0.03], atol=1e-6)
    with pytest.raises(ValueError, match="finite"):
        env.step([np.nan, 0.0])


def test_score_one_with_both_blocks_in_distinct_targets(env):
    obs, info = env.reset(
        options={"block_poses": [[0.51, 0.21, 0.3], [0.3, 0.19, 0.0]], "target_poses": TARGETS}
    )
    assert info["score"] == 1.0 and info["success"]
    assert list(info["block_target"]) == [1, 0]
    obs, reward, terminated, truncated, info = env.step([0.0, 0.0])
    assert terminated and info["score"] == 1.0


def test_score_half_with_one_block_in_a_target(env):
    _, info = env.reset(options={"block_poses": [[0.3, 0.2, 0.0], [0.5, -0.2, 0.0]], "target_poses": TARGETS})
    assert info["score"] == 0.5 and not info["success"]
    obs, _, terminated, _, info = env.step([0.0, 0.0])
    assert not terminated and info["score"] == 0.5


def test_two_blocks_in_one_target_count_once():
    obs = np.zeros(16)
    obs[[0, 1, 3, 4]] = [0.3, 0.2, 0.32, 0.21]
    obs[[10, 11, 13, 14]] = [0.3, 0.2, 0.5, 0.2]
    from cbet_pipeline.envs.blockpush.env import score_from_assignment

    assert list(blocks_in_targets(obs)) == [0, 0]
    assert score_from_assignment(blocks_in_targets(obs)) == 0.5


def test_goal_score_counts_the_goals_pairs():
    assert goal_score(np.array([1, 0]), np.array([1, 0])) == 1.0
    assert goal_score(np.array([1, -1]), np.array([1, 0])) == 0.5
    assert goal_score(np.array([0, 1]), np.array([1, 0])) == 0.0


def test_cameras_render_the_scene(env):
    env.reset(seed=0)
    frames = env.render_cameras()
    assert set(frames) == {"overhead", "front"}
    for img in frames.values():
        assert img.shape == (48, 48, 3) and img.dtype == np.uint8
        assert img.std() > 5  # not a blank image
    again = env.render_cameras()
    np.testing.assert_array_equal(frames["overhead"], again["overhead"])
    env.step([0.03, 0.03])
    env.step([0.03, 0.03])
    assert not np.array_equal(frames["overhead"], env.render_camera("overhead"))  # the pusher moved


def test_render_size_is_configurable():
    env = BlockPushMultimodalEnv(camera_size=(64, 80), cameras=("front",), render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (64, 80, 3)
    env.close()
    with pytest.raises(ValueError, match="unknown cameras"):
        BlockPushMultimodalEnv(cameras=("side",))


@pytest.mark.slow
def test_torch_optimizers_work_after_rendering_in_the_same_process():
    """Mesa's LLVM and Triton's clash unless Triton loads first (envs/rendering.py)."""
    import subprocess
    import sys

    code = (
        "from cbet_pipeline.envs.blockpush.env import BlockPushMultimodalEnv\n"
        "env = BlockPushMultimodalEnv(camera_size=32); env.reset(seed=0); env.render_cameras(); env.close()\n"
        "import torch\n"
        "torch.optim.AdamW([torch.zeros(2, requires_grad=True)])\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-2000:]


def test_metres_per_pixel_is_the_table_footprint_of_a_pixel():
    """Recorded in each camera's metadata: the overhead camera 1.05 m above the table with a
    42 degree field of view covers 2 x 1.05 x tan(21 deg) = 0.806 m across its pixels."""
    import math

    from cbet_pipeline.envs.blockpush.env import BlockPushMultimodalEnv
    from cbet_pipeline.recording import CameraSpec

    for size in (96, 128):
        env = BlockPushMultimodalEnv(camera_size=size)
        assert env.metres_per_pixel("overhead") == pytest.approx(2 * 1.05 * math.tan(math.radians(21)) / size)
        # farther along its oblique axis
        assert env.metres_per_pixel("front") > env.metres_per_pixel("overhead")
        env.close()
    assert CameraSpec("overhead", 96, 96, metres_per_pixel=0.0084).to_json()["metres_per_pixel"] == 0.0084
    assert "metres_per_pixel" not in CameraSpec("overhead", 96, 96).to_json()
