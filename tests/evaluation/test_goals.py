import dataclasses
import json
import logging

import numpy as np
import pyarrow as pa
import pytest

from cbet_pipeline.data import column_to_numpy, fixed_size_list
from cbet_pipeline.envs.blockpush.description import achieved_modes
from cbet_pipeline.envs.blockpush.env import blocks_in_targets
from cbet_pipeline.envs.kitchen.env import QPOS_DIMS, TASK_GOALS, TASK_QPOS
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation import GoalSet, build_goal_set
from cbet_pipeline.evaluation.goals import outcome_goal, playable_goal_set, split_outcomes

BLOCKPUSH = dataset_description("blockpush")

TARGETS = np.array([[0.3, 0.2], [0.5, 0.2]])
START = np.array([[0.3, -0.2], [0.5, -0.2]])


def _state(block0, block1) -> np.ndarray:
    s = np.zeros(16, dtype=np.float32)
    s[0:2], s[3:5] = block0, block1
    s[10:12], s[13:15] = TARGETS[0], TARGETS[1]
    return s


def _episode(final0, final1, length: int = 6) -> np.ndarray:
    """Blocks slide linearly from their start to the given final positions."""
    a = np.linspace(0.0, 1.0, length)[:, None]
    return np.stack([_state(START[0] + a[i] * (final0 - START[0]), START[1] + a[i] * (final1 - START[1]))
                     for i in range(length)])  # fmt: skip


def _tables(episodes: list[tuple[np.ndarray, str]]) -> tuple[pa.Table, pa.Table]:
    lengths = np.array([len(s) for s, _ in episodes])
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    steps = pa.table(
        {
            "episode_index": pa.array(np.repeat(np.arange(len(episodes), dtype=np.int32), lengths)),
            "state": fixed_size_list(np.concatenate([s for s, _ in episodes])),
        }
    )
    table = pa.table(
        {
            "episode_index": pa.array(np.arange(len(episodes), dtype=np.int32)),
            "episode_name": [f"ep{i}" for i in range(len(episodes))],
            "first_row": pa.array(first.astype(np.int64)),
            "length": pa.array(lengths.astype(np.int32)),
            "split": [split for _, split in episodes],
            "seed": pa.array(np.arange(len(episodes)) + 100, pa.int64()),
        }
    )
    return steps, table


def test_goal_set_keeps_only_solved_episodes_of_the_split_synthetic(caplog):
    t0, t1, off = TARGETS[0], TARGETS[1], np.array([0.2, -0.1])
    steps, episodes = _tables(
        [
            (_episode(t0, t1), "validation"),  # 0: solved, block0 -> target0
            (_episode(t0, off), "validation"),  # 1: only one block in
            (_episode(t1, t1 + 0.01), "validation"),  # 2: both in the *same* target
            (_episode(t1, t0), "train"),  # 3: solved, other split
            (_episode(t1, t0, length=8), "validation"),  # 4: solved, crossed
            (_episode(t0, t1, length=2), "validation"),  # 5: solved but shorter than a goal
        ]
    )
    with caplog.at_level(logging.WARNING):
        goals = build_goal_set(steps, episodes, BLOCKPUSH, "validation", num_goals=10, goal_length=3, seed=0)
    assert sorted(goals.episode_index.tolist()) == [0, 4]
    assert "only 2 validation goal candidates" in caplog.text
    k = goals.episode_index.tolist().index(4)
    np.testing.assert_array_equal(goals.outcome[k], [1, 0])
    assert goals.seed[k] == 104 and goals.episode_name[k] == "ep4"
    state = column_to_numpy(steps, "state")
    np.testing.assert_array_equal(goals.states[k], state[6 * 4 + 5 : 6 * 4 + 8])  # last 3 of episode 4
    np.testing.assert_array_equal(goals.initial_state[k], state[6 * 4])
    train = build_goal_set(steps, episodes, BLOCKPUSH, "train", num_goals=1)
    assert train.episode_index.tolist() == [3] and train.split == "train"
    with pytest.raises(ValueError, match="split must be"):
        build_goal_set(steps, episodes, BLOCKPUSH, "test", 1)
    only_unsolved, table = _tables([(_episode(t0, off), "validation")])
    with pytest.raises(ValueError, match="no validation episode"):
        build_goal_set(only_unsolved, table, BLOCKPUSH, "validation", 1)


def test_goal_set_from_recorded_play(tiny_dataset):
    steps, episodes = tiny_dataset.steps, tiny_dataset.episodes
    state = column_to_numpy(steps, "state")
    step_episode = steps.column("episode_index").to_numpy()
    split = np.asarray(episodes.column("split").to_pylist())
    recorded_score = episodes.column("score").to_numpy()  # the env's own verdict when recording
    recorded_mode = episodes.column("mode").to_numpy()  # the mode the scripted player chose
    for name in ("train", "validation"):
        goals = build_goal_set(steps, episodes, BLOCKPUSH, name, num_goals=50, goal_length=4, seed=3)
        expected = np.flatnonzero((split == name) & (recorded_score == 1.0))
        assert sorted(goals.episode_index.tolist()) == expected.tolist()
        assert goals.goal_length == 4 and goals.split == name
        for k, e in enumerate(goals.episode_index):
            rows = state[step_episode == e]
            np.testing.assert_array_equal(goals.states[k], rows[-4:])
            np.testing.assert_array_equal(goals.initial_state[k], rows[0])
            bt = blocks_in_targets(rows[-1])
            assert (bt >= 0).all() and bt[0] != bt[1]
            np.testing.assert_array_equal(goals.outcome[k], bt)
            assert goals.mode[k] == recorded_mode[e]
            assert goals.seed[k] == episodes.column("seed")[int(e)].as_py()
    # deterministic, and a smaller set is a prefix of a larger one with the same seed
    a = build_goal_set(steps, episodes, BLOCKPUSH, "validation", num_goals=3, seed=3)
    b = build_goal_set(steps, episodes, BLOCKPUSH, "validation", num_goals=50, seed=3)
    c = build_goal_set(steps, episodes, BLOCKPUSH, "validation", num_goals=3, seed=3)
    assert a.episode_index.tolist() == b.episode_index[:3].tolist() == c.episode_index.tolist()


def test_goal_set_json_round_trip_is_exact(tiny_dataset, tmp_path):
    goals = build_goal_set(
        tiny_dataset.steps, tiny_dataset.episodes, BLOCKPUSH, "validation", num_goals=4, seed=1
    )
    path = goals.save(tmp_path / "goals" / "heldout.json")
    loaded = GoalSet.load(path)
    assert loaded.split == goals.split and loaded.episode_name == goals.episode_name
    assert loaded.selection_seed == 1 and loaded.goal_length == goals.goal_length
    for name in ("episode_index", "seed", "states", "outcome", "mode", "initial_state"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(goals, name))
        assert getattr(loaded, name).dtype == getattr(goals, name).dtype, name
    raw = json.loads(path.read_text())
    assert raw["goals"][0]["episode_name"] == goals.episode_name[0]
    assert len(raw["goals"][0]["states"]) == goals.goal_length
    # block push has no order metrics
    assert loaded.first_reached is None and "first_reached" not in raw["goals"][0]
    ordered = dataclasses.replace(goals, first_reached=np.arange(len(goals) * 2).reshape(-1, 2))
    np.testing.assert_array_equal(GoalSet.load(ordered.save(tmp_path / "ordered.json")).first_reached,
                                  ordered.first_reached)  # fmt: skip
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not a goal set"):
        GoalSet.load(tmp_path / "bad.json")


def test_achieved_modes_rule():
    t0, t1, away = TARGETS[0], TARGETS[1], np.array([0.4, -0.2])
    # block1 reaches target0 at step 1, block0 reaches target1 at step 2: block1 first, crossed -> 3
    seq_a = np.stack([_state(away, away + 0.1), _state(away, t0), _state(t1, t0)])
    # block0 enters target0 at step 1, slips out, comes back; block1 in target1 at step 2 -> 0
    seq_b = np.stack([_state(t0, away), _state(away, t1), _state(t0, t1)])
    # both enter in the same step: block0 counts as first -> block0 first, block0->target1 = 1
    seq_c = np.stack([_state(away, away + 0.1), _state(t1, t0), _state(t1, t0)])
    seq_d = np.stack([_state(away, away), _state(t0, away), _state(t0, away)])  # one block only
    seq_e = np.stack([_state(away, away), _state(t0, t0), _state(t0, t0 + 0.01)])  # same target
    modes = achieved_modes(np.stack([seq_a, seq_b, seq_c, seq_d, seq_e]))
    assert modes.tolist() == [3, 0, 1, -1, -1]
    with pytest.raises(ValueError):
        achieved_modes(np.zeros((2, 16)))


def _kitchen_episode(*tasks: str, length: int = 12) -> np.ndarray:
    """[length, 89] states of the kitchen's reset pose with `tasks` done one after another."""
    states = np.zeros((length, 89), np.float32)
    states[:, QPOS_DIMS[0] + 23 : QPOS_DIMS[0] + 26] = (-0.27, 0.35, 1.62)  # the kettle on its stove
    for i, task in enumerate(tasks):
        dims = [QPOS_DIMS[0] + j for j in TASK_QPOS[task]]
        states[(i + 1) * length // (len(tasks) + 1) :, dims] = TASK_GOALS[task]
    return states


def test_the_visual_kitchen_takes_its_goals_of_the_papers_kinds_in_turn_and_drops_used_up_kinds(caplog):
    kitchen = dataset_description("kitchen_visual")
    steps, episodes = _tables([
        (_kitchen_episode("microwave"), "train"),
        (_kitchen_episode("top burner"), "train"),
        (_kitchen_episode("hinge cabinet", "kettle"), "train"),  # oven -> pot
        (_kitchen_episode("kettle", "hinge cabinet"), "train"),  # pot -> oven: no kind of the paper's
        (_kitchen_episode("bottom burner", "microwave"), "train"),  # not exactly one task: not a knob goal
        (_kitchen_episode("bottom burner"), "train"),
    ])  # fmt: skip
    with caplog.at_level(logging.WARNING):
        goals = build_goal_set(steps, episodes, kitchen, "train", num_goals=16, goal_length=3)
    by_kind = {
        k: sorted(goals.episode_name[i] for i in range(len(goals)) if goals.kinds[i] == k)
        for k in set(goals.kinds)
    }
    assert by_kind == {"knobs": ["ep1", "ep5"], "microwave_door": ["ep0"], "oven_then_pot": ["ep2"]}
    assert all(w == 11 for w in goals.window_end)  # the sequences' last frames
    oven_then_pot = goals.outcome[goals.kinds.index("oven_then_pot")]
    assert oven_then_pot.sum() == 2  # scored on both of its tasks
    assert "no train episode left has a 'oven_door' goal" in caplog.text


def test_goals_by_outcome_put_each_block_at_its_target_and_keep_the_rest():
    t0, t1 = TARGETS
    steps, episodes = _tables([(_episode(t0, t1), "validation"), (_episode(t1, t0), "train"),
                               (_episode(t1, t0, length=8), "validation")])  # fmt: skip
    goals = build_goal_set(steps, episodes, BLOCKPUSH, "validation", num_goals=2, goal_length=3)
    by_outcome = goals.by_outcome(BLOCKPUSH)
    assert by_outcome.episode_index.tolist() == goals.episode_index.tolist()
    np.testing.assert_array_equal(by_outcome.seed, goals.seed)
    assert all(name.endswith(":outcome") for name in by_outcome.episode_name)
    for k, outcome in enumerate(goals.outcome):
        frames = by_outcome.states[k]
        assert (frames == frames[-1]).all()  # an outcome has no motion: every frame the same state
        np.testing.assert_array_equal(frames[-1, [0, 1]], TARGETS[outcome[0]].astype(np.float32))
        np.testing.assert_array_equal(frames[-1, [3, 4]], TARGETS[outcome[1]].astype(np.float32))
        np.testing.assert_array_equal(frames[-1, 5:], goals.initial_state[k, 5:])  # the rest from the start
        np.testing.assert_array_equal(blocks_in_targets(frames[-1]), outcome)
    playable = playable_goal_set(steps, episodes, BLOCKPUSH, "validation", goal_length=2, seed=0)
    assert playable.outcome.tolist() == [[0, 1], [1, 0]] and playable.goal_length == 2
    assert set(playable.episode_index.tolist()) <= {0, 2} and (playable.mode == -1).all()
    assert playable.episode_name[0].startswith("block0_target=0,block1_target=1@ep")
    np.testing.assert_array_equal(split_outcomes(steps, episodes, BLOCKPUSH, "train"), [[1, 0]])
    frames = outcome_goal(BLOCKPUSH, {"block0_target": 1, "block1_target": 0}, goals.initial_state[0], 3)
    assert frames.shape == (3, 16) and blocks_in_targets(frames[-1]).tolist() == [1, 0]
    with pytest.raises(ValueError, match="not \\['block2_target'\\]"):
        BLOCKPUSH.outcome_of({"block2_target": 1})
    with pytest.raises(ValueError, match="names no playable outcomes"):
        playable_goal_set(
            steps, episodes, dataclasses.replace(BLOCKPUSH, playable_outcomes=()), "validation", 2
        )
    lying = dataclasses.replace(BLOCKPUSH, goal_from_outcome=lambda outcome, start: start)
    with pytest.raises(ValueError, match="the goal built for outcome \\[0, 1\\] reaches \\[-1, -1\\]"):
        lying.goal_states_of(np.array([[0, 1]]), goals.initial_state[:1])


def test_kitchen_goals_by_outcome_finish_exactly_the_asked_tasks_with_the_arm_at_its_start():
    kitchen = dataset_description("kitchen")
    assert len(kitchen.playable_outcomes) == 35 and all(sum(o) == 4 for o in kitchen.playable_outcomes)
    start = np.zeros((2, 89), dtype=np.float32)
    start[:, QPOS_DIMS[0] + np.arange(9)] = start[:, :9] = np.linspace(-1, 1, 9)  # an arm pose to keep
    start[:, [QPOS_DIMS[0] + 19, 19]] = 0.0  # the slide cabinet shut
    asked = np.stack([kitchen.outcome_of({"microwave": 1, "kettle": 1, "light_switch": 1, "top_burner": 1}),
                      kitchen.outcome_of({})])  # fmt: skip
    goal = kitchen.goal_states_of(asked, start)
    np.testing.assert_array_equal(kitchen.outcomes(goal), asked)
    np.testing.assert_array_equal(goal[:, :9], start[:, :9])  # the arm where it started
    np.testing.assert_array_equal(goal[1], start[1])  # nothing asked: nothing moved
    for task in ("microwave", "kettle"):
        dims = np.asarray(TASK_QPOS[task])
        np.testing.assert_allclose(goal[0, dims], TASK_GOALS[task], rtol=0, atol=1e-6)  # the observation
        np.testing.assert_allclose(goal[0, QPOS_DIMS[0] + dims], TASK_GOALS[task], rtol=0, atol=1e-6)
    door = kitchen.goal_states_of(kitchen.outcome_of({"hinge_cabinet": 1})[None], start[:1] - 0.01)
    left, right = QPOS_DIMS[0] + np.asarray(TASK_QPOS["hinge_cabinet".replace("_", " ")])
    assert door[0, left] == start[0, left] - 0.01 and door[0, right] == np.float32(
        1.45
    )  # play opens the right door only
    assert kitchen.label_of(asked[0]) == "top_burner+light_switch+microwave+kettle"
    assert kitchen.label_of(asked[1]) == "none"
    assert (
        dataset_description("kitchen_visual").goal_from_outcome is None
    )  # camera goals: no outcome draws them
