import numpy as np
import pytest
import torch

from cbet_pipeline.models.bins import fit_action_bins
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.training import TrainConfig, train
from cbet_pipeline.models.training_data import build_training_data
from cbet_pipeline.policy import Policy
from tests.models.test_windows_and_bins import make_tables


def setup(epochs=3, **model_kw):
    steps, episodes = make_tables()
    from cbet_pipeline.data.windows import split_arrays

    bins = fit_action_bins(split_arrays(steps, episodes, "train")["actions"], k=4)
    data = build_training_data(steps, episodes, bins.centers, window=3, goal_length=2, goal_keep=[0, 1])
    cfg = CBeTConfig(
        obs_dim=4,
        action_dim=2,
        n_bins=4,
        window=3,
        goal_length=2,
        n_layer=1,
        n_head=2,
        n_embd=16,
        offset_loss_scale=1.0,
        goal_keep=[0, 1],
        **model_kw,
    )
    return data, bins, cfg, TrainConfig(epochs=epochs, batch_size=8, lr=1e-3, validation_batches=2)


def test_training_lowers_the_loss():
    data, bins, cfg, tc = setup(epochs=8)
    torch.manual_seed(0)
    model = CBeT(cfg)
    result = train(model, data.train, data.validation, bins.centers, tc)
    assert len(result.history) == 8
    assert result.history[-1]["train_loss"] < result.history[0]["train_loss"]
    assert "validation_loss" in result.history[-1]
    assert result.samples_per_s > 0


def test_interrupted_training_resumes_from_the_last_checkpoint(tmp_path):
    data, bins, cfg, tc = setup(epochs=4)
    ckpt = tmp_path / "ckpt.pt"
    torch.manual_seed(0)
    straight = CBeT(cfg)
    full = train(straight, data.train, data.validation, bins.centers, tc)

    torch.manual_seed(0)
    first = CBeT(cfg)
    part = train(
        first,
        data.train,
        data.validation,
        bins.centers,
        tc,
        checkpoint_path=ckpt,
        data_fingerprint="d",
        stop_after_epochs=2,
    )  # "interrupted" after two epochs
    assert len(part.history) == 2 and ckpt.is_file()
    saved = torch.load(ckpt, weights_only=True)
    assert saved["epoch"] == 1 and "optimizer" in saved

    torch.manual_seed(123)  # a new process: different seed state, fresh weights
    second = CBeT(cfg)
    resumed = train(
        second, data.train, data.validation, bins.centers, tc, checkpoint_path=ckpt, data_fingerprint="d"
    )
    assert resumed.resumed_from_epoch == 2
    assert [r["epoch"] for r in resumed.history] == [0, 1, 2, 3]
    for a, b in zip(straight.state_dict().values(), second.state_dict().values()):
        torch.testing.assert_close(a, b)  # identical to the uninterrupted run
    assert resumed.history[-1]["train_loss"] == pytest.approx(full.history[-1]["train_loss"])


def test_a_checkpoint_of_another_run_is_not_resumed(tmp_path):
    data, bins, cfg, tc = setup(epochs=2)
    ckpt = tmp_path / "ckpt.pt"
    train(CBeT(cfg), data.train, None, bins.centers, tc, checkpoint_path=ckpt, data_fingerprint="a")
    again = train(CBeT(cfg), data.train, None, bins.centers, tc, checkpoint_path=ckpt, data_fingerprint="b")
    assert again.resumed_from_epoch == 0


def test_save_load_gives_identical_actions_under_a_fixed_seed(tmp_path):
    data, bins, cfg, tc = setup(epochs=1)
    model = CBeT(cfg)
    train(model, data.train, None, bins.centers, tc)
    policy = Policy(model, data.normalizer, bins.centers, seed=7)
    policy.save(tmp_path / "policy")
    loaded = Policy.load(tmp_path / "policy", seed=7)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(6, 5, 4)).astype(np.float32)
    goals = rng.normal(size=(5, 2, 4)).astype(np.float32)
    policy.reset(5)
    loaded.reset(5)
    for t in range(6):
        np.testing.assert_array_equal(policy.act_batch(obs[t], goals), loaded.act_batch(obs[t], goals))
    assert loaded.config == policy.config
    np.testing.assert_array_equal(loaded.normalizer.mean, data.normalizer.mean)


def test_policy_act_accepts_goal_shapes_and_keeps_history():
    data, bins, cfg, _ = setup()
    policy = Policy(CBeT(cfg), data.normalizer, bins.centers, seed=0)
    obs = np.zeros(4, np.float32)
    policy.reset()
    assert policy.act(obs, np.zeros((2, 4))).shape == (2,)
    assert policy.act(obs, np.zeros(4)).shape == (2,)  # one frame, repeated G times
    assert policy._filled == 2
    with pytest.raises(ValueError, match="goals must be"):
        policy.act_batch(np.zeros((3, 4)), np.zeros((3, 5, 4)))
    with pytest.raises(ValueError, match="observations must be"):
        policy.act_batch(np.zeros((3, 7)))
    with pytest.raises(ValueError, match="non-finite"):
        policy.act_batch(np.full((1, 4), np.nan))
    policy.reset(3)
    assert policy.act_batch(np.zeros((3, 4)), np.zeros((3, 4))).shape == (3, 2)


def test_weights_file_holds_only_tensors(tmp_path):
    data, bins, cfg, _ = setup()
    Policy(CBeT(cfg), data.normalizer, bins.centers).save(tmp_path / "p")
    state = torch.load(tmp_path / "p" / "model.pt", weights_only=True)
    assert all(isinstance(v, torch.Tensor) for v in state.values())
    (tmp_path / "p" / "config.json").write_text("{broken")
    with pytest.raises(ValueError, match="config.json"):
        Policy.load(tmp_path / "p")


def test_rows_of_ended_episodes_are_not_computed_and_the_others_act_as_before():
    # deterministic: the same actions with or without the mask
    data, bins, cfg, _ = setup(action_head="continuous")
    policy = Policy(CBeT(cfg), data.normalizer, bins.centers, seed=0)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(3, 5, 4)).astype(np.float32)
    goals = rng.normal(size=(5, 2, 4)).astype(np.float32)
    active = np.array([True, False, True, False, True])
    policy.reset(5)
    full = [policy.act_batch(obs[t], goals) for t in range(3)]
    policy.reset(5)
    masked = [policy.act_batch(obs[t], goals, active=active) for t in range(3)]
    for a, b in zip(full, masked):
        np.testing.assert_allclose(b[active], a[active], rtol=1e-6, atol=1e-6)
        assert not b[~active].any()
    assert not policy.act_batch(obs[0], goals, active=np.zeros(5, bool)).any()
