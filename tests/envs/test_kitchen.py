"""Franka Kitchen on the real gymnasium-robotics env (MuJoCo): the scripted primitives, replay
of a recording, the score, and kitchen recordings through ingest."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from cbet_pipeline.comparison.methods import SeedRecord
from cbet_pipeline.comparison.stage import kind_tables_markdown
from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.ingest import IngestConfig, ingest_recordings
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.envs.kitchen.collect import (
    COMBINATIONS,
    CollectConfig,
    draw_plan,
    feasible,
    play_plans,
)
from cbet_pipeline.envs.kitchen.description import VISUAL_KITCHEN_TASKS
from cbet_pipeline.envs.kitchen.env import (
    CAMERA_NAMES,
    NQ,
    NV,
    QPOS_DIMS,
    QVEL_DIMS,
    TASK_GOALS,
    TASK_QPOS,
    TASKS,
    KitchenConfig,
    KitchenEnv,
    task_completion,
)
from cbet_pipeline.envs.kitchen.metrics import goal_score, goal_selectivity, is_goal, outcome_metrics
from cbet_pipeline.envs.kitchen.protocol import paper_method_tables, paper_tables
from cbet_pipeline.envs.pool import EnvPool, EnvSpec
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.envs.rendering import mujoco
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.metrics import outcomes_by_kind
from cbet_pipeline.evaluation.rollout import run_rollouts, write_outcome_videos
from cbet_pipeline.recording import RecordingError, read_episode
from cbet_pipeline.recording.video import check_video
from studies.kitchen_primitives import all_primitives
from tests.conftest import damaged_copy


@pytest.mark.slow
def test_every_primitive_completes_its_task_from_reset_and_after_other_tasks():
    results = all_primitives(tries=20)
    failing = [r for r in results if min(r.from_reset, r.after_others) < 0.9 * r.tries]
    assert not failing, f"primitives below 18 of 20 (from reset, after two other tasks): {failing}"
    # two ways of doing each but the knobs
    assert all(len(r.strategies) >= 2 for r in results if "burner" not in r.task)


@pytest.mark.slow
def test_the_door_primitives_hold_their_grip_under_the_collect_action_noise():
    """`collect` executes the agent's action + N(0, 0.1) (DART): a door handle held by friction
    alone slipped out of the fingers under it (the microwave: 3 of 20)."""
    params = yaml.safe_load((Path(__file__).parents[2] / "conf/base/parameters_collect.yml").read_text())
    noise = params["kitchen"]["collect"]["executed_action_noise"]
    assert noise > 0
    results = all_primitives(tries=20, executed_action_noise=noise, tasks=("microwave", "hinge cabinet"))
    failing = [r for r in results if min(r.from_reset, r.after_others) < 0.9 * r.tries]
    assert not failing, f"door primitives below 18 of 20 under executed-action noise {noise}: {failing}"


def test_a_recorded_episode_replays_to_the_same_final_object_state(kitchen_recording):
    episode = read_episode(kitchen_recording / "episode_000000", load_frames=False)
    assert episode.state.shape[1] == 89 and episode.action.shape[1] == 9
    extra = episode.metadata["extra"]
    assert (
        extra["tasks_completed"] == ["microwave", "light switch"]
        and extra["label"][TASKS.index("microwave")] == 1
    )
    env = KitchenEnv()
    try:
        state, _ = env.reset(seed=episode.metadata["seed"])  # the env's noise stream, restored from its seed
        np.testing.assert_array_equal(state, episode.state[0])
        for action in episode.action[:-1]:
            state, *_ = env.step(action)
        np.testing.assert_array_equal(state, episode.state[-1])  # bit for bit: noisy obs, qpos and qvel
        # and from the recorded start state alone, with the noise off for the replay
        quiet = KitchenEnv(KitchenConfig(robot_noise_ratio=0.0, object_noise_ratio=0.0))
        quiet.reset(
            seed=0,
            options={"qpos": episode.state[0, list(QPOS_DIMS)], "qvel": episode.state[0, list(QVEL_DIMS)]},
        )
        for t, action in enumerate(episode.action[:-1]):
            # the env steps relative to the observed joints: feed it the ones the recording saw
            quiet.kitchen.robot_env._last_robot_qpos = episode.state[t, :9].astype(np.float64)
            quiet.step(action)
        objects = slice(9, NQ)
        np.testing.assert_allclose(quiet.data.qpos[objects], episode.state[-1, QPOS_DIMS[0]:QPOS_DIMS[0] + NQ][objects],
                                   atol=2e-3)  # fmt: skip
        quiet.close()
    finally:
        env.close()
    assert NV == len(QVEL_DIMS)


def test_score_counts_the_goals_tasks_in_any_order_and_ignores_extra_ones():
    goal = np.zeros((4, 7), int)
    goal[:, [0, 2, 5, 6]] = 1  # bottom burner, light switch, microwave, kettle
    done = np.zeros((4, 7), int)
    done[0, [6, 5, 2, 0]] = 1  # all four (the order is not part of the outcome)
    done[1, [0, 1, 3, 4]] = 1  # one of the goal's, three extra
    done[2, :] = 1  # everything: four, the extras are free
    np.testing.assert_array_equal(goal_score(done, goal), [4, 1, 4, 0])
    np.testing.assert_array_equal(is_goal(np.stack([goal[0], done[1], done[2]])), [True, True, False])
    first = np.tile(np.arange(7), (4, 1))
    goal_first = first.copy()
    goal_first[:, 0] = 99  # the goal did its bottom burner last
    m = outcome_metrics(done, goal, first, goal_first)
    assert m["kettle_rate"] == 0.5 and m["extra_tasks"] == (0 + 3 + 3 + 0) / 4
    assert m["order_match_rate"] == 0.0 and m["first_task_match_rate"] == 0.0  # both did bottom burner first
    two_goals = np.zeros((4, 7), int)
    two_goals[:2, 0], two_goals[2:, 1] = 1, 1  # half the goals want the bottom burner, half the top one
    follows, ignores = two_goals.copy(), np.zeros((4, 7), int)
    ignores[:, [0, 1]] = 1  # both burners whatever the goal
    assert goal_selectivity(follows, two_goals) == 1.0 and goal_selectivity(ignores, two_goals) == 0.0
    kitchen = dataset_description("kitchen")
    states = np.zeros((1, 3, 89), np.float32)
    states[0, 1, QPOS_DIMS[0] + 22] = -0.75  # the microwave open at step 1, closed again at step 2
    outcome, first_reached = kitchen.trajectory_outcomes(states)
    assert outcome[0, TASKS.index("microwave")] == 1 and first_reached[0, TASKS.index("microwave")] == 1
    assert task_completion(states[0, 2])[TASKS.index("microwave")] == 0


def test_plans_hold_their_combinations_out_of_training_and_cover_every_task():
    plans = play_plans(CollectConfig(num_plans=24, heldout_combinations=3))
    train = [p for p in plans if not p.heldout]
    heldout = [p for p in plans if p.heldout]
    assert len(train) == 24 and len(heldout) == 3 and set(TASKS) <= {t for p in train for t in p.tasks}
    assert not {frozenset(p.tasks) for p in heldout} & {frozenset(p.tasks) for p in train}
    assert all(tuple(sorted(p.tasks, key=TASKS.index)) in COMBINATIONS and feasible(p.tasks) for p in plans)
    assert not feasible(("hinge cabinet", "kettle", "slide cabinet")) and feasible(
        ("slide cabinet", "hinge cabinet")
    )
    # the share holds however many plans
    many = play_plans(CollectConfig(num_plans=300, heldout_combinations=3))
    drawn = [draw_plan(many, 0.11, seed) for seed in range(2000)]
    assert 0.09 < np.mean([p.heldout for p in drawn]) < 0.13 and len({p.tasks for p in drawn}) > 250


def test_the_visual_kitchen_plays_one_to_four_of_its_tasks_with_each_length_as_common():
    config = CollectConfig(tasks=VISUAL_KITCHEN_TASKS, plan_lengths=(1, 2, 3, 4), num_plans=205,
                           heldout_combinations=0, heldout_episode_fraction=0.0)  # fmt: skip
    plans = play_plans(config)
    assert len({p.tasks for p in plans}) == 205 and {t for p in plans for t in p.tasks} == set(
        VISUAL_KITCHEN_TASKS
    )
    lengths = np.array([len(draw_plan(plans, 0.0, seed).tasks) for seed in range(2000)])
    assert all(0.2 < np.mean(lengths == n) < 0.3 for n in (1, 2, 3, 4))
    with pytest.raises(ValueError, match="distinct orders"):
        CollectConfig(tasks=("microwave", "kettle"), plan_lengths=(2,), num_plans=3, heldout_combinations=0)
    with pytest.raises(ValueError, match="plan_lengths"):
        CollectConfig(tasks=("microwave",), plan_lengths=(2,), num_plans=1, heldout_combinations=0)
    # weighted lengths, and fresh sequences of fixed plans held out (the unseen conditionings)
    fresh = (("microwave",), ("hinge cabinet", "kettle"))
    config = dataclasses.replace(config, plan_length_weights=(0.3, 0.4, 0.2, 0.1), heldout_plans=fresh)
    plans = play_plans(config)
    drawn = [
        draw_plan(plans, 0.2, seed, dict(zip((1, 2, 3, 4), (0.3, 0.4, 0.2, 0.1)))) for seed in range(2000)
    ]
    trained = np.array([len(p.tasks) for p in drawn if not p.heldout])
    assert 0.35 < np.mean(trained == 2) < 0.45 and 0.05 < np.mean(trained == 4) < 0.15
    held = [p.tasks for p in drawn if p.heldout]
    assert 0.17 < len(held) / 2000 < 0.23 and 0.4 < held.count(fresh[0]) / len(held) < 0.6  # each as often
    with pytest.raises(ValueError, match="held-out plan"):
        dataclasses.replace(config, heldout_plans=(("light switch",),))  # not one of the play's tasks


def test_the_kitchen_views_show_each_task_done_where_the_scene_cameras_miss_the_oven_door():
    """Pixels (of 96 x 96) that change by more than 30 in some channel when one task is done."""
    env = KitchenEnv(camera_size=96, cameras=CAMERA_NAMES)
    try:
        env.reset(seed=0)
        start, before = env.data.qpos.copy(), env.render_cameras()
        left, right = before["front_left"], before["front_right"]
        assert left.shape == (96, 96, 3) and left.dtype == np.uint8 and left.std() > 20
        assert (np.abs(left.astype(int) - right).max(-1) > 30).mean() > 0.3  # two views, not one
        changed = {}
        for task in VISUAL_KITCHEN_TASKS:
            env.data.qpos[:] = start
            env.data.qpos[list(TASK_QPOS[task])] = TASK_GOALS[task]
            mujoco.mj_forward(env.model, env.data)
            after = env.render_cameras()
            changed[task] = {
                c: int((np.abs(after[c].astype(int) - before[c]).max(-1) > 30).sum()) for c in after
            }
        for task in ("microwave", "hinge cabinet", "kettle"):
            assert min(changed[task]["front_left"], changed[task]["front_right"]) > 50, changed[task]
        for task in ("bottom burner", "top burner"):  # a burner lights: a few pixels
            assert max(changed[task]["front_left"], changed[task]["front_right"]) >= 5, changed[task]
        assert changed["hinge cabinet"]["left_cap"] == changed["hinge cabinet"]["right_cap"] == 0
    finally:
        env.close()


def test_kitchen_recordings_ingest_with_tasks_labels_and_pinned_splits(kitchen_recording):
    result = ingest_recordings(kitchen_recording, IngestConfig(validation_fraction=0.0, workers=1))
    kitchen = dataset_description("kitchen")
    kitchen.check_recorded(column_to_numpy(result.steps, "state").shape[1], 9, "kitchen test")
    episodes = Episodes.of(result.episodes)
    assert list(episodes.split) == ["train", "validation"]  # the held-out combination, whatever the hash says
    assert result.episodes.column("tasks_completed").to_pylist()[0] == ["microwave", "light switch"]
    labels = episodes.labels(7)
    assert labels[1].tolist() == [float(t == "slide cabinet") for t in TASKS]
    with pytest.raises(ValueError, match="labels have 7 dims"):
        episodes.labels(4)
    with pytest.raises(ValueError, match="dataset 'blockpush' has 16"):
        dataset_description("blockpush").check_recorded(89, 9, str(kitchen_recording))


@pytest.mark.parametrize("damage, problem", [
    (lambda s: s["state"].__setitem__((5, 40), np.nan), "state holds 1 non-finite values \\(NaN\\), first at step 5"),
    (lambda s: s.__setitem__("action", s["action"][:, :7]), "different|action size"),
])  # fmt: skip
def test_bad_kitchen_recordings_get_the_named_errors(kitchen_recording, tmp_path, damage, problem):
    root = damaged_copy(kitchen_recording, tmp_path / "raw", "episode_000001", damage)
    with pytest.raises(RecordingError, match=problem) as err:
        ingest_recordings(root, IngestConfig(workers=1))
    assert "episode_000001" in str(err.value)


def test_a_bad_label_or_split_in_the_metadata_is_refused(kitchen_recording, tmp_path):
    root = tmp_path / "raw"
    shutil.copytree(kitchen_recording, root)
    meta_path = root / "episode_000001" / "metadata.json"
    meta = json.loads(meta_path.read_text())
    meta["extra"]["split"] = "test"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(RecordingError, match="episode_000001.*extra.split is 'test'"):
        ingest_recordings(root, IngestConfig(workers=1))
    meta["extra"]["split"] = "validation"
    meta["extra"]["label"] = [1.0, float("nan")]
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(RecordingError, match="episode_000001.*extra.label"):
        ingest_recordings(root, IngestConfig(workers=1))


def test_a_scene_with_distractors_steps_as_the_plain_one_and_shows_them():
    """The paper's distractors, evaluation only: drawn-only bodies, so the physics is the scene's own."""
    plain = KitchenEnv(
        KitchenConfig(max_episode_steps=30), camera_size=64, cameras=("front_left", "front_right")
    )
    busy = KitchenEnv(KitchenConfig(max_episode_steps=30, distractors=4), camera_size=64,
                      cameras=("front_left", "front_right"))  # fmt: skip
    try:
        assert busy.model.nbody == plain.model.nbody + 4 and busy.model.nq == plain.model.nq
        states = [env.reset(seed=3)[0] for env in (plain, busy)]
        np.testing.assert_array_equal(*states)
        rng = np.random.default_rng(0)
        for _ in range(15):
            action = rng.uniform(-1, 1, 9)
            np.testing.assert_array_equal(plain.step(action)[0], busy.step(action)[0])  # bit for bit
        for camera in ("front_left", "front_right"):  # and both cameras see them
            changed = (
                np.abs(plain.render_camera(camera).astype(int) - busy.render_camera(camera)).max(-1) > 30
            )
            assert changed.sum() > 20, camera
    finally:
        plain.close()
        busy.close()
    with pytest.raises(ValueError, match="distractors"):
        KitchenConfig(distractors=5)


def test_an_env_pool_builds_the_scene_an_evaluation_asks_for_and_refuses_unknown_options():
    simulator = dataset_description("kitchen_visual").require_simulator()
    with EnvPool(simulator, workers=1) as pool:
        pool.load([EnvSpec(0, 1)], camera_size=32, max_steps=5, options={"distractors": 2})
        (env,) = pool._workers[0]._holder.slice.envs  # the local worker's slice
        body = [mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, f"distractor{i}") for i in range(3)]
        assert body[0] >= 0 and body[1] >= 0 and body[2] == -1 and env.kitchen.model is env.model
        obs, _ = pool.reset()
        assert obs.shape == (1, 89)
        with pytest.raises(ValueError, match=r"takes the env options \['distractors'\], not \['lights'\]"):
            pool.load([EnvSpec(0, 1)], camera_size=32, max_steps=5, options={"lights": 0})


def test_the_papers_tables_count_successes_per_conditional_and_each_task_of_a_pair():
    names = dataset_description("kitchen_visual").outcome_names
    col = {n: i for i, n in enumerate(names)}
    kinds, goal, done, score = [], [], [], []
    for kind, goal_tasks, outcomes in (
        ("oven_door", ["hinge_cabinet"], [["hinge_cabinet"], []]),
        (
            "oven_then_pot",
            ["hinge_cabinet", "kettle"],
            [["hinge_cabinet", "kettle"], ["kettle", "microwave"]],
        ),
    ):
        for got in outcomes:
            g, o = np.zeros(len(names)), np.zeros(len(names))
            g[[col[t] for t in goal_tasks]], o[[col[t] for t in got]] = 1, 1
            kinds.append(kind), goal.append(g), done.append(o), score.append(float((g * o).sum()))
    tables = paper_tables(outcomes_by_kind(kinds, np.array(goal), np.array(done), np.array(score), names))
    assert "| oven_door | 1/2 | 9/10 |" in tables and "| cumulative | 1/2 | 24/50 |" in tables
    assert "| oven_then_pot | (1, 2)/2 | (5, 4)/10 |" in tables and "| tasks per run | 1.50 | 1.1 |" in tables


def test_the_papers_tables_per_method_average_the_seeds_beside_the_papers_rows():
    """The comparison's Tables 4 and 5: each seed's per-kind scores as successes of trials, a row
    per method; a goal set whose scores some seed lacks (the training goals not evaluated) is left out."""
    trials = {"knobs": 20, "oven_door": 10, "microwave_door": 10, "pot": 10,
              "oven_then_pot": 10, "microwave_then_oven": 10, "pot_then_microwave": 10}  # fmt: skip
    per_seed = {"cbet": ([0.5, 1.0, 0.7, 0.5, 1.0, 1.5, 0.5], [0.6, 0.8, 0.7, 0.3, 0.8, 1.5, 0.7]),
                "bet": ([0.25, 0.6, 0.1, 0.0, 0.6, 0.7, 0.1], [0.25, 0.6, 0.1, 0.0, 0.6, 0.7, 0.1])}  # fmt: skip
    records = [SeedRecord(m, seed, {f"heldout_{k}_goal_score": v for k, v in zip(trials, scores)})
               for m, seeds in per_seed.items() for seed, scores in enumerate(seeds)]  # fmt: skip
    tables = kind_tables_markdown(
        records, ["cbet", "bet"], {"heldout": trials, "train": trials}, paper_method_tables
    )
    assert "### heldout goals" in tables and "### train goals" not in tables
    assert (
        "| cbet | 11.0/20 (10, 12) | 9.0/10 (10, 8) | 7.0/10 (7, 7) | 4.0/10 (5, 3) | 31.0/50 (32, 30) |"
        in tables
    )
    assert "| cbet, paper | 3/20 | 9/10 | 7/10 | 5/10 | 24/50 |" in tables
    assert "| bet, paper | 5/20 | 6/10 | 1/10 | 0/10 | 12/50 |" in tables
    assert "| cbet | 0.90 | 1.50 | 0.60 | 1.00 (1.00, 1.00) |" in tables
    assert (
        "| cbet, paper | 0.90 | 1.60 | 0.80 | 1.10 |" in tables
        and "| bet, paper | 0.60 | 0.70 | 0.10 | 0.47 |" in tables
    )


def test_envs_of_one_scene_share_a_renderer_and_each_draws_its_own_state():
    """A rollout worker holds up to 40 kitchen envs: one GL context each ran it out of memory."""
    a, b = (KitchenEnv(camera_size=48, cameras=("front_left",)) for _ in range(2))
    try:
        a.reset(seed=0)
        b.reset(seed=0)
        b.data.qpos[list(TASK_QPOS["microwave"])] = TASK_GOALS["microwave"]
        mujoco.mj_forward(b.model, b.data)
        frame_a, frame_b = a.render_camera("front_left"), b.render_camera("front_left")
        assert a._renderer is b._renderer
        assert (np.abs(frame_a.astype(int) - frame_b).max(-1) > 30).sum() > 20  # b's open microwave
        np.testing.assert_array_equal(a.render_camera("front_left"), frame_a)  # and a's own state again
    finally:
        a.close()
        b.close()


class _RecordedActions:
    """Plays a recording's actions open-loop: from the recording's seed the env repeats it bit for bit."""

    goal_length, conditioning, label_dim, cameras = 1, "goal", 0, ("front_left",)

    def __init__(self, actions: np.ndarray):
        self.actions, self.t = actions, 0

    def seed(self, seed: int) -> None: ...

    def reset(self, num_envs: int = 1) -> None:
        self.t = 0

    def act_batch(self, observations, goals=None, labels=None, images=None, active=None) -> np.ndarray:
        self.t += 1
        return self.actions[None, self.t - 1]


def test_a_rollout_stopped_at_its_goal_ends_the_step_the_goals_tasks_are_done_and_is_filmed(kitchen_recording,
                                                                                            tmp_path):  # fmt: skip
    episode = read_episode(kitchen_recording / "episode_000000", load_frames=False)
    done = task_completion(episode.state)
    both = int(
        np.flatnonzero(done[:, [TASKS.index("microwave"), TASKS.index("light switch")]].all(axis=1))[0]
    )
    goals = GoalSet("train", [0], ["episode_000000"], [episode.metadata["seed"]], episode.state[None, -1:],
                    done[None, -1], [-1], episode.state[None, 0])  # fmt: skip
    kitchen = dataset_description("kitchen")
    length = len(episode.action) - 1
    result = run_rollouts(_RecordedActions(episode.action), goals, kitchen, rollouts_per_goal=1, max_steps=length,
                          workers=1, progress=False, stop_at_goal=True, camera_size=32,
                          frame_store=tmp_path / "frames.npy")  # fmt: skip
    assert both < length and result.steps.tolist() == [both] and result.score.tolist() == [2.0]
    (video,) = write_outcome_videos(result, kitchen, None, tmp_path / "frames.npy", tmp_path / "videos")
    assert (
        video.name == "all_success_rollout_0000.mp4"
        and check_video(video, both + 1, size=(32, 32)) == both + 1
    )
    with pytest.raises(ValueError, match="stop_at_goal needs outcomes that stay reached"):
        run_rollouts(
            _RecordedActions(episode.action), goals, dataset_description("blockpush"), stop_at_goal=True
        )
