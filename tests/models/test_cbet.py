import math

import numpy as np
import pytest
import torch

from cbet_pipeline.models.cbet import CBeT, CBeTConfig, bet_loss, focal_loss, nearest_bin, sample_actions


def tiny_config(**kw) -> CBeTConfig:
    base = dict(
        obs_dim=6,
        action_dim=2,
        n_bins=4,
        window=4,
        goal_length=2,
        n_layer=2,
        n_head=2,
        n_embd=16,
        dropout=0.0,
        offset_loss_scale=10.0,
    )
    return CBeTConfig(**{**base, **kw})


def test_focal_loss_matches_hand_computation():
    logits = torch.tensor([[[2.0, 0.0, -1.0]], [[0.5, 0.5, 0.0]]])  # [B=2, T=1, K=3]
    target = torch.tensor([[0], [2]])
    p0 = math.exp(2) / (math.exp(2) + 1 + math.exp(-1))
    p1 = 1 / (2 * math.exp(0.5) + 1)
    expected = (-((1 - p0) ** 2) * math.log(p0) - ((1 - p1) ** 2) * math.log(p1)) / 2
    assert focal_loss(logits, target, gamma=2.0).item() == pytest.approx(expected, rel=1e-6)
    # gamma = 0 is plain cross-entropy
    ce = torch.nn.functional.cross_entropy(logits.reshape(2, 3), target.reshape(2))
    assert focal_loss(logits, target, gamma=0.0).item() == pytest.approx(ce.item(), rel=1e-6)


def test_bet_loss_uses_the_true_bins_offset():
    centers = torch.tensor([[0.0, 0.0], [1.0, 1.0]])
    actions = torch.tensor([[[0.9, 1.2]]])  # nearest centre: bin 1, true offset (-0.1, 0.2)
    logits = torch.tensor([[[0.0, 0.0]]])
    offsets = torch.tensor([[[[5.0, 5.0], [0.1, 0.1]]]])  # bin 0's offset must be ignored
    out = bet_loss(logits, offsets, actions, centers, gamma=2.0, offset_loss_scale=100.0)
    expected_offset = ((0.1 + 0.1) ** 2 + (0.1 - 0.2) ** 2) / 2
    assert out["offset_loss"].item() == pytest.approx(expected_offset, rel=1e-5)
    expected_class = -(0.5**2) * math.log(0.5)
    assert out["class_loss"].item() == pytest.approx(expected_class, rel=1e-5)
    assert out["loss"].item() == pytest.approx(expected_class + 100 * expected_offset, rel=1e-5)
    assert nearest_bin(actions, centers).tolist() == [[1]]


def test_shapes_of_the_head():
    cfg = tiny_config()
    model = CBeT(cfg)
    logits, offsets = model(torch.randn(3, 4, 6), torch.randn(3, 2, 6))
    assert logits.shape == (3, 4, 4) and offsets.shape == (3, 4, 4, 2)


@pytest.mark.parametrize("kw", [{}, {"conditioning": "none"}, {"conditioning": "label", "label_dim": 3},
                                {"action_head": "continuous"}])  # fmt: skip
def test_acting_on_the_last_token_alone_gives_the_full_forward_last_output(kw):
    torch.manual_seed(0)
    model = CBeT(tiny_config(**kw)).eval()
    obs, goal, label = torch.randn(5, 4, 6), torch.randn(5, 2, 6), torch.randn(5, 3)
    label = label if kw.get("conditioning") == "label" else None
    logits, out = model(obs, goal, label)
    last_logits, last_out = model.forward_last(obs, goal, label)
    torch.testing.assert_close(last_out, out[:, -1], rtol=1e-5, atol=1e-6)
    if logits is None:
        assert last_logits is None
    else:
        torch.testing.assert_close(last_logits, logits[:, -1], rtol=1e-5, atol=1e-6)


def test_causality_later_observations_do_not_change_earlier_outputs():
    torch.manual_seed(0)
    model = CBeT(tiny_config()).eval()
    obs, goal = torch.randn(1, 4, 6), torch.randn(1, 2, 6)
    logits, offsets = model(obs, goal)
    changed = obs.clone()
    changed[:, 2:] += 5.0
    logits2, offsets2 = model(changed, goal)
    torch.testing.assert_close(logits[:, :2], logits2[:, :2])
    torch.testing.assert_close(offsets[:, :2], offsets2[:, :2])
    assert not torch.allclose(logits[:, 2:], logits2[:, 2:])


def test_latest_only_dims_are_seen_at_the_last_step_alone():
    torch.manual_seed(0)
    model = CBeT(tiny_config(latest_only=[4, 5])).eval()
    obs, goal = torch.randn(2, 4, 6), torch.randn(2, 2, 6)
    logits, _ = model(obs, goal)
    earlier = obs.clone()
    earlier[:, :-1, 4:] += 5.0  # the speed's history: not seen
    torch.testing.assert_close(model(earlier, goal)[0], logits)
    latest = obs.clone()
    latest[:, -1, 4:] += 5.0  # the current speed: seen
    assert not torch.allclose(model(latest, goal)[0][:, -1], logits[:, -1])
    torch.testing.assert_close(
        model.forward_last(latest, goal)[0], model(latest, goal)[0][:, -1], rtol=1e-5, atol=1e-6
    )


def test_goal_tokens_condition_every_output():
    torch.manual_seed(0)
    model = CBeT(tiny_config()).eval()
    obs = torch.randn(1, 4, 6)
    a, _ = model(obs, torch.randn(1, 2, 6))
    b, _ = model(obs, torch.randn(1, 2, 6))
    assert (a - b).abs().amax(dim=-1).min() > 1e-4  # every position sees the goal


def test_label_conditioning_concatenates_the_label():
    cfg = tiny_config(conditioning="label", label_dim=4)
    model = CBeT(cfg).eval()
    obs = torch.randn(2, 4, 6)
    a, _ = model(obs, label=torch.eye(4)[[0, 0]])
    b, _ = model(obs, label=torch.eye(4)[[0, 3]])
    torch.testing.assert_close(a[0], b[0])
    assert not torch.allclose(a[1], b[1])
    with pytest.raises(ValueError, match="label"):
        model(obs)


def test_unconditional_model_has_no_goal_tokens():
    model = CBeT(tiny_config(conditioning="none"))
    assert model.pos.shape[1] == 4
    logits, _ = model(torch.randn(2, 4, 6))
    assert logits.shape == (2, 4, 4)


def test_sampling_follows_the_logits_and_adds_the_offset():
    centers = torch.tensor([[0.0, 0.0], [1.0, -1.0]])
    logits = torch.tensor([[-20.0, 20.0]]).repeat(100, 1)
    offsets = torch.tensor([[[0.0, 0.0], [0.1, 0.2]]]).repeat(100, 1, 1)
    g = torch.Generator().manual_seed(0)
    actions = sample_actions(logits, offsets, centers, 1.0, g)
    torch.testing.assert_close(actions, torch.tensor([[1.1, -0.8]]).repeat(100, 1))
    # at temperature 1 both bins of equal logits are drawn
    bins = sample_actions(torch.zeros(2000, 2), torch.zeros(2000, 2, 2), centers, 1.0, g)[:, 0]
    assert 0.4 < bins.mean().item() < 0.6
    # a high temperature flattens a peaked distribution
    peaked = torch.tensor([[3.0, 0.0]]).repeat(4000, 1)
    cold = sample_actions(peaked, torch.zeros(4000, 2, 2), centers, 1.0, g)[:, 0].mean().item()
    hot = sample_actions(peaked, torch.zeros(4000, 2, 2), centers, 10.0, g)[:, 0].mean().item()
    assert hot > cold + 0.2


def test_config_validation():
    with pytest.raises(ValueError, match="multiple of n_head"):
        tiny_config(n_embd=15)
    with pytest.raises(ValueError, match="label_dim"):
        tiny_config(conditioning="label")
    cfg = tiny_config(obs_keep=[0, 1])
    assert CBeTConfig.from_dict(__import__("json").loads(cfg.to_json())) == cfg
    assert np.isclose(cfg.offset_loss_scale, 10.0)


def test_input_noise_perturbs_kept_dims_only_while_training():
    torch.manual_seed(0)
    model = CBeT(tiny_config(input_noise=0.5, obs_keep=[0, 1, 2], goal_keep=[0]))
    obs, goal = torch.zeros(3, 4, 6), torch.zeros(3, 2, 6)
    noisy_obs, noisy_goal = model._noisy(obs, model.obs_keep), model._noisy(goal, model.goal_keep)
    assert noisy_obs[..., :3].abs().min() > 0 and noisy_obs[..., 3:].abs().max() == 0
    assert noisy_goal[..., :1].std() == pytest.approx(0.5, rel=0.5) and noisy_goal[..., 1:].abs().max() == 0
    model.eval()  # no noise at inference: the policy is deterministic given its sampler's seed
    assert torch.equal(model(obs, goal)[0], model(obs, goal)[0])
    model.train()
    assert not torch.equal(model(obs, goal)[0], model(obs, goal)[0])
    with pytest.raises(ValueError, match="input_noise"):
        tiny_config(input_noise=-1.0)


def test_goal_dropout_trains_some_batches_without_their_goal():
    from cbet_pipeline.data.windows import Batch

    torch.manual_seed(0)
    model = CBeT(tiny_config(goal_dropout=0.5))
    obs, goal, actions = torch.randn(2, 4, 6), torch.randn(2, 2, 6), torch.rand(2, 4, 2)
    batch = Batch(obs=obs, actions=actions, action_bins=torch.zeros(2, 4, dtype=torch.long), goal=goal, labels=None,
                  start=torch.zeros(2), goal_start=torch.zeros(2))  # fmt: skip
    centers = torch.rand(4, 2)
    model.eval()  # no dropout of any kind while the losses below are compared
    with_goal, without = (bet_loss(*model(obs, g), actions, centers, batch.action_bins, 2.0, 10.0)["loss"]
                          for g in (goal, None))  # fmt: skip
    model.train()  # goal dropout applies only in training; the net itself has dropout 0
    seen = {round(float(model.losses(batch, centers)["loss"]), 5) for _ in range(40)}
    assert seen == {round(float(with_goal), 5), round(float(without), 5)}  # both kinds of batch happen
    model.eval()
    assert all(
        float(model.losses(batch, centers)["loss"]) == pytest.approx(float(with_goal)) for _ in range(5)
    )
    with pytest.raises(ValueError, match="goal_dropout"):
        tiny_config(goal_dropout=1.0)
