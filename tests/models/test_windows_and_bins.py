import numpy as np
import pyarrow as pa
import pytest
import torch

from cbet_pipeline.data.tables import fixed_size_list
from cbet_pipeline.data.windows import (
    Normalizer,
    ObservationProcessor,
    WindowSampler,
    keep_mask,
    split_arrays,
)
from cbet_pipeline.models.bins import ActionBins, fit_action_bins


def make_tables(lengths=(20, 15, 30, 12), splits=("train", "validation", "train", "train")):
    rng = np.random.default_rng(0)
    n = sum(lengths)
    episode = np.repeat(np.arange(len(lengths)), lengths)
    state = rng.normal(size=(n, 4)).astype(np.float32)
    state[:, 0] = episode  # dim 0 tells a row's episode, dim 1 its step
    state[:, 1] = np.concatenate([np.arange(k) for k in lengths])
    action = rng.normal(size=(n, 2)).astype(np.float32)
    action[episode == 1] += 100.0  # validation actions are far away from the rest
    steps = pa.table(
        {
            "episode_index": pa.array(episode.astype(np.int32)),
            "state": fixed_size_list(state),
            "action": fixed_size_list(action),
        }
    )
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    episodes = pa.table(
        {
            "episode_index": pa.array(np.arange(len(lengths), dtype=np.int32)),
            "first_row": pa.array(first),
            "length": pa.array(np.array(lengths, np.int32)),
            "split": pa.array(list(splits)),
            "mode": pa.array(np.zeros(len(lengths), np.int32)),
        }
    )
    return steps, episodes


def raw_sampler(arrays, window=3, goal_length=2, rule="random_future", future_offset=0, pad_end=False):
    identity = Normalizer(np.zeros(4, np.float32), np.ones(4, np.float32))
    return WindowSampler(
        arrays["states"],
        arrays["actions"],
        arrays["first_row"],
        arrays["length"],
        window,
        goal_length,
        ObservationProcessor(identity),
        np.zeros((3, 2), np.float32),
        rule,
        future_offset=future_offset,
        pad_end=pad_end,
    )


@pytest.mark.parametrize("rule", ["random_future", "episode_end", "end_or_future"])
def test_goal_windows_lie_strictly_in_the_same_episodes_future(rule):
    steps, episodes = make_tables()
    arrays = split_arrays(steps, episodes, "train")
    sampler = raw_sampler(arrays, rule=rule)
    g = torch.Generator().manual_seed(0)
    seen_goal_starts, at_end = set(), []
    for _ in range(20):
        b = sampler.batch(torch.arange(len(sampler)), g)
        ep_obs, t_obs = b.obs[..., 0], b.obs[..., 1]
        ep_goal, t_goal = b.goal[..., 0], b.goal[..., 1]
        assert (ep_goal == ep_obs[:, :1]).all() and (ep_obs == ep_obs[:, :1]).all()
        assert (t_obs[:, 1:] - t_obs[:, :-1] == 1).all() and (t_goal[:, 1:] - t_goal[:, :-1] == 1).all()
        assert (t_goal[:, 0] > t_obs[:, -1] + 1).all()  # t' > t + T
        length = torch.as_tensor(arrays["length"])[_episode_pos(arrays, ep_obs[:, 0])]
        assert (t_goal[:, -1] <= length - 1).all()
        if rule == "episode_end":
            assert (t_goal[:, -1] == length - 1).all()
        at_end.append((t_goal[:, -1] == length - 1).float())
        seen_goal_starts |= set(b.goal_start.tolist())
    if rule != "episode_end":
        assert len(seen_goal_starts) > 20  # goals are resampled, not fixed
    if rule == "end_or_future":  # half at the end, beside the random futures that land there too
        assert 0.5 < torch.cat(at_end).mean() < 0.7


def test_random_episode_goals_come_from_anywhere_in_the_same_episode():
    steps, episodes = make_tables()
    arrays = split_arrays(steps, episodes, "train")
    sampler = raw_sampler(arrays, rule="random_episode")
    b = sampler.batch(torch.arange(len(sampler)).repeat(20), torch.Generator().manual_seed(0))
    ep_obs, t_obs, ep_goal, t_goal = b.obs[..., 0], b.obs[..., 1], b.goal[..., 0], b.goal[..., 1]
    assert (ep_goal == ep_obs[:, :1]).all()
    length = torch.as_tensor(arrays["length"])[_episode_pos(arrays, ep_obs[:, 0])]
    assert (t_goal[:, 0] >= 0).all() and (t_goal[:, -1] <= length - 1).all()
    assert (t_goal[:, 0] <= t_obs[:, 0]).any() and (t_goal[:, 0] > t_obs[:, -1]).any()  # before and after
    with pytest.raises(ValueError, match="unknown goal rule"):
        raw_sampler(arrays, rule="random_past")


def test_future_frame_lies_offset_steps_after_the_window_or_at_its_episodes_end():
    steps, episodes = make_tables()
    arrays = split_arrays(steps, episodes, "train")
    b = raw_sampler(arrays, future_offset=10).batch(torch.arange(len(raw_sampler(arrays))))
    ep_obs, t_obs = b.obs[..., 0], b.obs[..., 1]
    ep_future, t_future = b.future_goal[..., 0], b.future_goal[..., 1]
    length = torch.as_tensor(arrays["length"])[_episode_pos(arrays, ep_obs[:, 0])]
    assert b.future_goal.shape == (len(b.obs), 1, 4) and (ep_future == ep_obs[:, :1]).all()
    expected = torch.minimum(t_obs[:, -1] + 10, length - 1.0)
    assert (t_future[:, 0] == expected).all()
    assert (t_future[:, 0] == t_obs[:, -1] + 10).any() and (t_future[:, 0] < t_obs[:, -1] + 10).any()
    assert raw_sampler(arrays).batch(torch.arange(4)).future_goal is None
    with pytest.raises(ValueError, match="future_offset"):
        raw_sampler(arrays, future_offset=-1)


def test_padded_windows_start_at_every_step_and_repeat_the_episodes_last_frame():
    steps, episodes = make_tables()
    arrays = split_arrays(steps, episodes, "train")
    sampler = raw_sampler(arrays, window=5, goal_length=1, pad_end=True)
    assert len(sampler) == int((arrays["length"] - 1).sum())  # every step but the last starts one
    b = sampler.batch(torch.arange(len(sampler)), torch.Generator().manual_seed(0))
    ep_obs, t_obs, ep_goal, t_goal = b.obs[..., 0], b.obs[..., 1], b.goal[..., 0], b.goal[..., 1]
    length = torch.as_tensor(arrays["length"])[_episode_pos(arrays, ep_obs[:, 0])].float()
    assert (ep_obs == ep_obs[:, :1]).all() and (ep_goal == ep_obs[:, :1]).all()
    expected = torch.minimum(t_obs[:, :1] + torch.arange(5), length[:, None] - 1)
    assert (t_obs == expected).all() and (t_obs[:, -1] == length - 1).any()  # padded with the last frame
    unclamped = t_obs[:, :1] + torch.arange(5)
    assert (b.inside == (unclamped <= length[:, None] - 1)).all() and not b.inside.all()  # padding marked
    assert (t_goal[:, 0] <= length - 1).all() and (
        t_goal[:, 0] >= torch.minimum(t_obs[:, 0] + 6, length - 1)
    ).all()


def _episode_pos(arrays, episode_values):
    ids = torch.as_tensor(arrays["episode_index"]).long()
    return torch.stack([(ids == int(e)).nonzero()[0, 0] for e in episode_values])


def test_windows_cover_every_valid_start_once_per_epoch():
    steps, episodes = make_tables()
    arrays = split_arrays(steps, episodes, "train")
    sampler = raw_sampler(arrays)
    # train episodes have lengths 20, 30, 12 -> starts L - G - T = 15, 25, 7
    assert len(sampler) == 15 + 25 + 7
    starts = torch.cat([b.start for b in sampler.epoch(8, torch.Generator().manual_seed(1))])
    assert sorted(starts.tolist()) == sorted(sampler.start.tolist())


def test_masks_zero_dims_after_normalisation():
    steps, episodes = make_tables()
    arrays = split_arrays(steps, episodes, "train")
    norm = Normalizer.fit(arrays["states"])
    sampler = WindowSampler(
        arrays["states"],
        arrays["actions"],
        arrays["first_row"],
        arrays["length"],
        3,
        2,
        ObservationProcessor(norm, obs_keep=[0, 1], goal_keep=[2]),
        np.zeros((3, 2), np.float32),
    )
    b = sampler.batch(torch.arange(5))
    assert (b.obs[..., 2:] == 0).all() and (b.goal[..., [0, 1, 3]] == 0).all()
    assert b.goal[..., 2].abs().sum() > 0
    assert keep_mask(3, None).tolist() == [1, 1, 1]


def test_kmeans_sees_training_actions_only():
    steps, episodes = make_tables()
    train_actions = split_arrays(steps, episodes, "train")["actions"]
    assert (np.abs(train_actions) < 50).all()
    bins = fit_action_bins(train_actions, k=4, seed=0)
    assert (np.abs(bins.centers) < 50).all()  # no centre pulled towards the +100 validation actions
    assert bins.n_actions == 20 + 30 + 12


def test_mirrored_bins_cover_both_turns_alike():
    # all the turns one way: plain bins only cover that side, mirrored ones both, at the same places
    rng = np.random.default_rng(0)
    actions = np.stack([rng.normal(0.0, 0.02, size=400), rng.choice([0.2, 0.6], size=400)], axis=1)
    actions[:, 1] += rng.normal(0.0, 0.02, size=400)
    assert (fit_action_bins(actions, k=4).centers[:, 1] > 0).all()
    mirrored = fit_action_bins(actions, k=4, mirror_dims=(1,))
    np.testing.assert_allclose(np.sort(mirrored.centers[:, 1]), [-0.6, -0.2, 0.2, 0.6], atol=0.01)
    # the inertia is the actions' own, not that of the actions and their mirror together
    own = ((actions - mirrored.centers[mirrored.assign(actions)]) ** 2).sum()
    assert mirrored.inertia == pytest.approx(own, rel=1e-3)
    with pytest.raises(ValueError, match="mirror_dims"):
        fit_action_bins(actions, k=4, mirror_dims=(2,))


def test_bins_round_trip_and_reject_bad_files(tmp_path):
    bins = fit_action_bins(np.random.default_rng(0).normal(size=(100, 2)), k=5)
    bins.save(tmp_path / "bins.json")
    again = ActionBins.load(tmp_path / "bins.json")
    np.testing.assert_array_equal(again.centers, bins.centers)
    (tmp_path / "bad.json").write_text(
        '{"k": 2, "centers": [[1, NaN], [0, 0]], "inertia": 1, "n_actions": 3, "seed": 0}'
    )
    with pytest.raises(ValueError, match="bad.json"):
        ActionBins.load(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="at least k"):
        fit_action_bins(np.zeros((3, 2)), k=5)


def test_observation_processor_gives_the_same_bits_in_numpy_and_torch():
    """The sampler (NumPy) and the policy (torch) process observations through one object."""
    rng = np.random.default_rng(0)
    states = rng.normal(size=(50, 4)).astype(np.float32)
    processor = ObservationProcessor(Normalizer.fit(states), obs_keep=[0, 1, 3], goal_keep=[1])
    as_numpy = processor.observations(states)
    as_torch = processor.observations(torch.from_numpy(states)).numpy()
    assert as_numpy.dtype == np.float32 and np.array_equal(as_numpy, as_torch)
    assert (as_numpy[:, 2] == 0).all() and (processor.goals(states)[:, [0, 2, 3]] == 0).all()
