import numpy as np
import pytest

from cbet_pipeline.data import column_to_numpy
from cbet_pipeline.envs.blockpush.env import goal_score
from cbet_pipeline.envs.pool import EnvPool
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation import (
    RolloutPolicy,
    RolloutResult,
    RolloutWorkerError,
    build_goal_set,
    run_rollouts,
)
from cbet_pipeline.evaluation.rollout import filmed_rollouts
from cbet_pipeline.recording import read_video

from .policies import GoalSteeringPolicy, RandomModePolicy

BLOCKPUSH = dataset_description("blockpush")


class RecordingPolicy(RandomModePolicy):
    """Random-mode play that remembers what run_rollouts handed it."""

    def __init__(self) -> None:
        super().__init__()
        self.goal_args: list[object] = []
        self.num_envs = -1

    def reset(self, num_envs: int = 1) -> None:
        super().reset(num_envs)
        self.num_envs = num_envs

    def act_batch(self, observations, goals=None, labels=None, images=None, active=None):
        self.goal_args.append(goals)
        return super().act_batch(observations, goals)


def _outcome(result: RolloutResult) -> dict[str, np.ndarray]:
    return {
        "outcome": result.outcome,
        "score": result.score,
        "steps": result.steps,
        "achieved_mode": result.achieved_mode,
        "initial_obs": result.initial_obs,
        "final_obs": result.final_obs,
        "trace": result.trace,
    }


def test_policies_follow_the_protocol():
    assert isinstance(GoalSteeringPolicy(), RolloutPolicy)
    assert isinstance(RandomModePolicy(), RolloutPolicy)


def test_goal_steering_beats_unconditional_play(tiny_dataset):
    goals = build_goal_set(tiny_dataset.steps, tiny_dataset.episodes, BLOCKPUSH, "validation", num_goals=8)
    assert len(goals) >= 5
    steered = run_rollouts(GoalSteeringPolicy(), goals, BLOCKPUSH, rollouts_per_goal=6, max_steps=300, workers=1,
                           progress=False)  # fmt: skip
    n = len(goals) * 6
    assert steered.num_rollouts == n and steered.conditioned and steered.split == "validation"
    np.testing.assert_array_equal(steered.goal_index, np.repeat(np.arange(len(goals)), 6))
    np.testing.assert_array_equal(steered.score, goal_score(steered.outcome, steered.goal_outcome))
    assert steered.score.mean() >= 0.8, steered.score
    # a finished rollout stopped because its blocks sat in distinct targets, or at the cap
    solved = (steered.outcome >= 0).all(1) & (steered.outcome[:, 0] != steered.outcome[:, 1])
    assert np.all(solved | (steered.steps == 300))
    assert np.all((steered.achieved_mode >= 0) == solved)

    play = RecordingPolicy()
    free = run_rollouts(play, goals, BLOCKPUSH, rollouts_per_goal=6, max_steps=300, workers=1, conditioned=False,
                        progress=False)  # fmt: skip
    assert not free.conditioned and play.num_envs == n
    assert play.goal_args and all(g is None for g in play.goal_args)
    # A random mode matches the goal's assignment about half the time (~0.47 expected).
    assert free.score.mean() <= 0.75, free.score.mean()
    assert steered.score.mean() - free.score.mean() >= 0.2
    assert free.env_steps_per_s > 0 and free.total_env_steps == free.steps.sum()


@pytest.mark.slow
def test_layouts_come_from_goal_seeds_and_workers_agree(tiny_dataset, tmp_path):
    steps, episodes = tiny_dataset.steps, tiny_dataset.episodes
    goals = build_goal_set(steps, episodes, BLOCKPUSH, "train", num_goals=3, seed=2)
    kwargs = dict(
        rollouts_per_goal=2, max_steps=120, record_video_for=3, camera_size=32, seed=5, progress=False
    )
    one = run_rollouts(GoalSteeringPolicy(), goals, BLOCKPUSH, workers=1, video_dir=tmp_path / "w1", **kwargs)
    two = run_rollouts(GoalSteeringPolicy(), goals, BLOCKPUSH, workers=2, video_dir=tmp_path / "w2", **kwargs)
    # workers that ran another set of envs first (one env: one worker's slice) give the same rollouts
    with EnvPool(BLOCKPUSH.require_simulator(), workers=2) as pool:
        other = build_goal_set(steps, episodes, BLOCKPUSH, "train", num_goals=1, seed=3)
        run_rollouts(GoalSteeringPolicy(), other, BLOCKPUSH, max_steps=20, progress=False, pool=pool)
        again = run_rollouts(
            GoalSteeringPolicy(), goals, BLOCKPUSH, video_dir=tmp_path / "pool", pool=pool, **kwargs
        )
    for result in (two, again):
        for name, value in _outcome(one).items():
            np.testing.assert_array_equal(getattr(result, name), value, err_msg=name)
    assert len(again.video_paths) == 3

    # env i starts exactly where its goal episode was recorded to start
    state = column_to_numpy(steps, "state")
    first_row = episodes.column("first_row").to_numpy()
    np.testing.assert_array_equal(one.initial_obs, state[first_row[one.goal_episode_index]])
    np.testing.assert_array_equal(one.seed, goals.seed[one.goal_index])
    # both rollouts of a goal share the layout: same targets, same block starts
    np.testing.assert_array_equal(one.initial_obs[0::2], one.initial_obs[1::2])
    assert not np.array_equal(one.trace[0], one.trace[1])  # ...and differ through the policy only

    # videos: 3 rollouts spread over the run, written by the worker that owns each env, one frame per state
    filmed = filmed_rollouts(len(one.steps), 3)
    for result in (one, two):
        assert [p.name.split("_goal")[0] for p in result.video_paths] == [f"rollout_{i:04d}" for i in filmed]
        for i, path in zip(filmed, result.video_paths):
            frames = read_video(path, expected_frames=int(result.steps[i]) + 1)
            assert frames.shape[1:] == (32, 32, 3)


def test_bad_policy_output_stops_the_run_and_frees_the_workers(tiny_dataset):
    goals = build_goal_set(tiny_dataset.steps, tiny_dataset.episodes, BLOCKPUSH, "train", num_goals=2)

    class NaNPolicy(GoalSteeringPolicy):
        def act_batch(self, observations, goals=None, labels=None, images=None, active=None):
            actions = super().act_batch(observations, goals)
            actions[1] = np.nan
            return actions

    with pytest.raises(ValueError, match=r"non-finite actions at step 0 for rollouts \[1\]"):
        run_rollouts(NaNPolicy(), goals, BLOCKPUSH, max_steps=5, workers=2, progress=False)
    with pytest.raises(ValueError, match="goals of 5 frames"):
        run_rollouts(
            GoalSteeringPolicy(goal_length=5), goals, BLOCKPUSH, max_steps=5, workers=1, progress=False
        )
    with pytest.raises(ValueError, match="video_dir"):
        run_rollouts(
            GoalSteeringPolicy(), goals, BLOCKPUSH, max_steps=5, workers=1, record_video_for=1, progress=False
        )


def test_a_failing_worker_reports_its_traceback(tiny_dataset, tmp_path):
    goals = build_goal_set(tiny_dataset.steps, tiny_dataset.episodes, BLOCKPUSH, "train", num_goals=2)
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("")  # the worker cannot create its video folder here
    with pytest.raises(
        RolloutWorkerError, match=r"(?s)rollout worker \d failed.*(FileExistsError|NotADirectoryError)"
    ):
        run_rollouts(GoalSteeringPolicy(), goals, BLOCKPUSH, max_steps=5, workers=2, record_video_for=1,
                     camera_size=32, video_dir=not_a_dir / "videos", progress=False)  # fmt: skip


def test_filmed_rollouts_are_spread_over_the_pool_workers():
    for n, count, workers in ((100, 2, 2), (100, 3, 2), (7, 2, 2), (40, 4, 4)):
        filmed = filmed_rollouts(n, count)
        assert len(set(filmed.tolist())) == count and filmed.max() < n
        slices = np.array_split(np.arange(n), workers)
        per_worker = [len(set(filmed.tolist()) & set(s.tolist())) for s in slices]
        assert max(per_worker) - min(per_worker) <= 1, (n, count, per_worker)  # no worker films two more
    assert filmed_rollouts(5, 9).tolist() == [0, 1, 2, 3, 4] and filmed_rollouts(5, 0).size == 0
