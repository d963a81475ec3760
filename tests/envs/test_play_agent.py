import collections

import numpy as np

from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset
from cbet_pipeline.envs.blockpush.env import BlockPushMultimodalEnv
from cbet_pipeline.envs.blockpush.play_agent import NUM_MODES, ScriptedPlayAgent, mode_of, mode_plan


def test_mode_plan_covers_four_distinct_modes():
    plans = {mode_plan(m) for m in range(NUM_MODES)}
    assert len(plans) == 4
    for m in range(NUM_MODES):
        (b0, t0), (b1, t1) = mode_plan(m)
        assert {b0, b1} == {0, 1} and {t0, t1} == {0, 1}
        assert mode_of((b0, b1), tuple(dict(mode_plan(m))[b] for b in (0, 1))) == m


def test_play_agent_completes_pushes_and_covers_modes():
    env = BlockPushMultimodalEnv()
    modes = collections.Counter()
    pushes, lengths, hesitation_steps = [], [], 0
    for ep in range(100):
        agent = ScriptedPlayAgent(np.random.default_rng([ep, 1]))
        obs, info = env.reset(seed=ep)
        modes[agent.reset()] += 1
        steps = 0
        while steps < 300:
            steps += 1
            action = agent.act(obs)
            hesitation_steps += int(np.linalg.norm(action) < 0.006)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated or agent.done:
                break
        lengths.append(steps)
        pushes += agent.outcome(obs)
    env.close()
    completion = np.mean([p["in_target"] for p in pushes])
    assert completion >= 0.9, completion
    assert sorted(modes) == [0, 1, 2, 3]
    assert all(12 <= modes[m] <= 38 for m in range(4)), modes  # ~25 each: a 3-sigma band
    # play, not a perfect oracle: some failures, re-approaches and pauses are in the data
    assert completion < 1.0
    assert sum(p["reapproaches"] for p in pushes) > 0
    assert hesitation_steps > 0
    assert max(lengths) < 300


def test_collection_writes_episodes_in_parallel(tmp_path):
    summary = collect_play_dataset(tmp_path / "raw", CollectConfig(num_episodes=4, workers=2, camera_size=32))
    dirs = sorted(p.name for p in (tmp_path / "raw").iterdir())
    assert dirs == [f"episode_{i:06d}" for i in range(4)]
    assert summary.episodes == 4 and summary.steps > 40
    assert sum(summary.episodes_per_mode.values()) == 4
    # same seed, same data
    again = collect_play_dataset(tmp_path / "raw2", CollectConfig(num_episodes=2, workers=1, camera_size=32))
    a = np.load(tmp_path / "raw" / "episode_000001" / "streams.npz")
    b = np.load(tmp_path / "raw2" / "episode_000001" / "streams.npz")
    np.testing.assert_array_equal(a["state"], b["state"])
    assert again.episodes == 2
