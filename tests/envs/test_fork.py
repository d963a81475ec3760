"""The fork road: the scripted driver, the camera, replay, the score rules, goal kinds and bad recordings."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cbet_pipeline.data import column_to_numpy
from cbet_pipeline.data.ingest import IngestConfig, ingest_recordings
from cbet_pipeline.envs.collection import episode_seed
from cbet_pipeline.envs.fork.collect import CollectConfig, drive_episode, record_episode
from cbet_pipeline.envs.fork.driver import DriverConfig
from cbet_pipeline.envs.fork.env import (
    ASPHALT,
    GRASS,
    HEADING,
    IN_GOAL,
    SPEED,
    STATE_NAMES,
    ForkRoadConfig,
    ForkRoadEnv,
    X,
    Y,
)
from cbet_pipeline.envs.fork.metrics import goal_score, is_goal, route_of
from cbet_pipeline.envs.fork.road import ForkGeometry
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.goals import GoalSet, build_goal_set
from cbet_pipeline.recording import RecordingError, read_episode
from tests.conftest import damaged_copy

FORK = dataset_description("fork")


@pytest.fixture(scope="module")
def fork_recording(tmp_path_factory):
    """Four recorded drives at 48 px (two per route with these seeds)."""
    root = tmp_path_factory.mktemp("fork") / "raw"
    config = CollectConfig(camera_size=48)
    env = ForkRoadEnv(camera_size=48)
    try:
        outcomes = [
            record_episode(env, root / f"episode_{i:06d}", episode_seed(0, i), config) for i in range(4)
        ]
    finally:
        env.close()
    assert sorted(o["route"] for o in outcomes) == [0, 0, 1, 1]
    return root


@pytest.mark.slow
def test_the_scripted_driver_reaches_the_goal_on_its_route_in_100_seeds():
    env = ForkRoadEnv(render_mode=None, cameras=())
    results = [drive_episode(env, seed, 350, DriverConfig()) for seed in range(100)]
    assert np.mean([r["success"] for r in results]) >= 0.98
    assert 30 <= sum(r["route"] for r in results) <= 70  # both routes, chosen at random
    lengths = [r["num_steps"] for r in results]
    assert 150 <= np.median(lengths) <= 300 and max(lengths) <= 350


def _frame_at(state: np.ndarray, size: int = 96) -> np.ndarray:
    env = ForkRoadEnv(camera_size=size)
    env.reset(options={"state": state})
    frame = env.render_camera("topdown")
    env.close()
    return frame


def test_frames_are_drawn_and_the_two_branches_look_different():
    g = ForkGeometry()
    x = g.fork_x + g.taper_length + g.branch_length / 2
    left, right = (
        _frame_at(np.array([x, sign * g.branch_offset, 0, 10, 0, 0, 0, 0, 0, 0])) for sign in (-1, 1)
    )
    start = _frame_at(np.array([10.0, 0, 0, 10, 0, 0, 0, 0, 0, 0]))
    for frame in (left, right, start):
        assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
        assert frame.std() > 10  # not a blank (grey) surface: SDL's dummy driver would draw nothing
    assert (left != right).any(axis=-1).mean() > 0.005  # the markers and the borders
    yellow = lambda f: ((f[..., 0] > 150) & (f[..., 1] > 150) & (f[..., 2] < 80)).sum()  # noqa: E731
    blue = lambda f: ((f[..., 2] > 200) & (f[..., 0] < 150)).sum()  # noqa: E731
    assert yellow(left) > 20 and blue(left) == 0  # the left branch's obstacles
    assert blue(right) > 20 and yellow(right) == 0  # the right branch's landmarks
    with pytest.raises(ValueError, match="unknown camera"):
        ForkRoadEnv(cameras=("front",))


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_process_drawing_the_camera_still_dies_on_sigterm():
    """SDL's signal handlers would swallow SIGTERM (a pool worker then never ends): they stay off."""
    script = textwrap.dedent("""
        from cbet_pipeline.envs.fork.env import ForkRoadEnv
        env = ForkRoadEnv(camera_size=32)
        env.reset(seed=0)
        env.render_camera("topdown")
        caught = int(next(l for l in open("/proc/self/status") if l.startswith("SigCgt")).split()[1], 16)
        print("caught" if caught >> 14 & 1 else "default")  # bit 14: SIGTERM (15)
    """)
    env = {k: v for k, v in os.environ.items() if k != "SDL_NO_SIGNAL_HANDLERS"}
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.split()[-1] == "default", out.stdout + out.stderr


def test_the_camera_fills_every_lane_in_view_with_asphalt():
    """Both branches' surfaces are drawn wherever they are in view (highway-env's own ground
    drawing left stretches of the branches unfilled at the fork)."""
    g = ForkGeometry()
    env = ForkRoadEnv(camera_size=96)
    for x in (g.fork_x + 5.0, g.rejoin_x - 10.0):
        env.reset(options={"state": np.array([x, 0, 0, 10, 0, 0, 0, 0, 0, 0])})
        frame = env.render_camera("topdown")
        surface = env.viewer.sim_surface
        centres = [
            lane.position(s, 0.0) for lane, _ in env.ground_outlines for s in np.arange(0, lane.length, 1.0)
        ]
        pixels = [surface.vec2pix(p) for p in centres]
        inside = [(px, py) for px, py in pixels if 2 <= px < 94 and 2 <= py < 94]
        colours = [tuple(int(v) for v in frame[py, px]) for px, py in inside]
        assert len(inside) > 50 and GRASS not in colours, x  # asphalt, or the car and lines drawn over it
        assert colours.count(ASPHALT) > 0.75 * len(colours)
    env.close()


def test_a_recorded_drive_replays_to_the_same_states(fork_recording):
    episode = read_episode(fork_recording / "episode_000001", load_frames=True)
    states, actions = episode.state, episode.action
    assert states.shape[1] == len(STATE_NAMES) and episode.frames["topdown"].shape[1:] == (48, 48, 3)
    env = ForkRoadEnv(render_mode=None, cameras=())
    replayed = [env.reset(seed=episode.metadata["seed"])[0]]
    for action in actions[:-1]:
        replayed.append(env.step(action)[0])
    np.testing.assert_allclose(np.stack(replayed), states, atol=1e-5)
    assert states[-1, IN_GOAL] == 1
    # and from a recorded state: the same pose
    start = env.reset(options={"state": states[40]})[0]
    np.testing.assert_allclose(start[[X, Y, HEADING, SPEED]], states[40, [X, Y, HEADING, SPEED]], atol=1e-5)


def test_score_rules_follow_the_paper():
    # outcome columns: left route, right route, goal area, off road
    left_goal, right_goal, goal_area = [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]
    rollouts = np.array([[1, 0, 1, 0], [0, 1, 1, 0], [1, 0, 0, 0], [1, 0, 1, 1], [1, 1, 1, 0]])
    for goal, expected in (
        (left_goal, [1, 0, 0, 0, 0]),
        (right_goal, [0, 1, 0, 0, 0]),
        (goal_area, [1, 1, 0, 0, 1]),
    ):
        np.testing.assert_array_equal(goal_score(rollouts, np.array([goal] * 5)), expected)
    np.testing.assert_array_equal(is_goal(rollouts), [True, True, False, False, False])
    states = np.zeros((3, 4, len(STATE_NAMES)))
    states[0, 1:, 4] = 1
    states[1, 2, 5] = 1
    states[2, 1, 4] = states[2, 2, 5] = 1
    np.testing.assert_array_equal(route_of(states), [0, 1, -1])


def test_goal_sets_hold_route_frames_and_the_goal_area_in_turn(fork_recording, tmp_path):
    result = ingest_recordings(fork_recording, IngestConfig(validation_fraction=0.0, workers=1))
    goals = build_goal_set(result.steps, result.episodes, FORK, "train", num_goals=6, goal_length=3, seed=0)
    assert goals.kinds == ["route", "route", "goal_area", "route", "route", "goal_area"]
    state = column_to_numpy(result.steps, "state")
    for k in range(len(goals)):
        if goals.kinds[k] == "route":  # a frame in the middle of its branch: it shows the route
            assert goals.outcome[k].tolist() in ([1, 0, 0, 0], [0, 1, 0, 0]) and goals.mode[k] in (0, 1)
        else:  # the goal area: either route is right
            assert goals.outcome[k].tolist() == [0, 0, 1, 0] and goals.mode[k] == -1
    np.testing.assert_array_equal(state[goals.window_rows(result.episodes)], goals.states)
    # one route goal per drive
    assert len(set(goals.episode_index[np.array(goals.kinds) == "route"].tolist())) == 4
    again = GoalSet.load(goals.save(tmp_path / "goals.json"))
    assert again.kinds == goals.kinds and again.window_end.tolist() == goals.window_end.tolist()


@pytest.mark.parametrize("damage, problem", [
    (lambda s: s["state"].__setitem__((7, SPEED), np.inf), "state holds 1 non-finite values \\(inf\\), first at step 7"),
    (lambda s: s.__setitem__("state", s["state"][:, :8]), "different|state size"),
])  # fmt: skip
def test_bad_fork_recordings_are_refused_by_name(fork_recording, tmp_path, damage, problem):
    root = damaged_copy(fork_recording, tmp_path / "raw", "episode_000002", damage)
    with pytest.raises(RecordingError, match=problem) as err:
        ingest_recordings(root, IngestConfig(workers=1))
    assert "episode_000002" in str(err.value)
    with pytest.raises(ValueError, match="dataset 'fork' has 10"):
        FORK.check_recorded(8, 2, str(root))


def test_sdl_dummy_driver_is_refused(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    with pytest.raises(RuntimeError, match="draw nothing"):
        ForkRoadEnv(config=ForkRoadConfig())
