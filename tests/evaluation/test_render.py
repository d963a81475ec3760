import numpy as np

from cbet_pipeline.envs.blockpush.env import BlockPushMultimodalEnv
from cbet_pipeline.envs.blockpush.render import GoalOverlayRenderer, GoalVideoRecorder
from cbet_pipeline.recording import read_video


def _goal_state(obs: np.ndarray) -> np.ndarray:
    """The layout's own targets, with block0 in target1 and block1 in target0."""
    goal = obs.copy()
    goal[0:2], goal[3:5] = obs[13:15], obs[10:12]
    return goal


def test_goal_markers_change_the_pixels_and_not_the_physics():
    env = BlockPushMultimodalEnv(camera_size=64, cameras=("overhead",))
    renderer = GoalOverlayRenderer(env.model, 64, 64)
    try:
        obs, _ = env.reset(seed=7)
        qpos = env.data.qpos.copy()
        plain = renderer.render(env.data)
        marked = renderer.render(env.data, _goal_state(obs))
        again = renderer.render(env.data)
        np.testing.assert_array_equal(plain, again)  # markers live only in that one frame's scene
        np.testing.assert_array_equal(plain, env.render_camera("overhead"))  # same view as the env's
        changed = np.abs(plain.astype(int) - marked.astype(int)).max(axis=-1) > 10
        assert changed.sum() > 20, changed.sum()
        np.testing.assert_array_equal(env.data.qpos, qpos)
        # the ghosts sit in the upper (target) half of the overhead image, not on the blocks
        rows = np.flatnonzero(changed.any(axis=1))
        assert rows.max() < 40, rows
    finally:
        renderer.close()
        env.close()


def test_goal_video_has_one_frame_per_capture(tmp_path):
    env = BlockPushMultimodalEnv(camera_size=32, cameras=("overhead",))
    obs, _ = env.reset(seed=3)
    recorder = GoalVideoRecorder(env.model, tmp_path / "v.mp4", _goal_state(obs), size=32, fps=10)
    try:
        recorder.capture(env)
        for _ in range(4):
            env.step(np.array([0.02, 0.02], dtype=np.float32))
            recorder.capture(env)
    finally:
        path = recorder.close()
        env.close()
    frames = read_video(path, expected_frames=5)
    assert frames.shape == (5, 32, 32, 3) and frames.dtype == np.uint8
