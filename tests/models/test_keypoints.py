"""The spatial-softmax keypoint head and the keypoint C-BeT built on it, on constructed maps."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cbet_pipeline.data.windows import Normalizer, ObservationProcessor, WindowSampler
from cbet_pipeline.models.keypoint_cbet import KeypointCBeT, KeypointCBeTConfig
from cbet_pipeline.models.keypoints import SpatialSoftmax


def _peak_head(channels: int = 1) -> SpatialSoftmax:
    """One keypoint that follows channel 0, with a low temperature: the expectation sits on the peak."""
    head = SpatialSoftmax(channels, 6, 8, keypoints=1, temperature=0.05)
    with torch.no_grad():
        head.project.weight.zero_()
        head.project.weight[0, 0] = 1.0
        head.project.bias.zero_()
    return head.eval()


@pytest.mark.parametrize("k", [1, 2, 5])
def test_moving_a_peak_by_k_cells_moves_the_keypoint_by_k_over_w(k):
    head = _peak_head()
    maps = torch.zeros(2, 1, 6, 8)
    maps[0, 0, 2, 1] = 1.0  # row 2, column 1
    maps[1, 0, 2, 1 + k] = 1.0  # the same peak k columns to the right
    (x0, y0), (x1, y1) = head(maps).tolist()
    assert x1 - x0 == pytest.approx(k / 8, abs=0.01)
    assert y1 == pytest.approx(y0, abs=1e-6) and y0 == pytest.approx(2.5 / 6, abs=0.01)
    down = torch.zeros(1, 1, 6, 8)
    down[0, 0, 2 + 1, 1] = 1.0
    assert head(down)[0, 1].item() - y0 == pytest.approx(1 / 6, abs=0.01)


def test_keypoints_lie_in_the_image_and_the_temperature_is_learnable():
    head = SpatialSoftmax(16, 6, 6, keypoints=4)
    out = head(torch.randn(3, 16, 6, 6))
    assert out.shape == (3, 8) and ((out > 0) & (out < 1)).all()
    out.sum().backward()
    assert head.log_temperature.grad is not None and head.project.weight.grad is not None
    with pytest.raises(ValueError, match="6x6"):
        head(torch.randn(1, 16, 3, 3))


def _tiny_model(seed: int = 0) -> KeypointCBeT:
    torch.manual_seed(seed)
    config = KeypointCBeTConfig.for_maps(["overhead", "front"], [4, 3, 3], low_dim=2, action_dim=2, n_bins=3,
                                         window=2, goal_length=2, n_layer=1, n_head=1, n_embd=8, keypoints=3)  # fmt: skip
    return KeypointCBeT(config)


def test_the_keypoint_policy_is_deterministic_in_eval_mode():
    model = _tiny_model().eval()
    maps = {c: torch.randn(5, 4, 3, 3) for c in ("overhead", "front")}
    low = torch.randn(5, 2)
    a, b = model.observation_features(maps, low), model.observation_features(maps, low)
    assert a.shape == (5, 2 * 2 * 3 + 2)
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    torch.testing.assert_close(a[:, -2:], low)  # proprio passes through unchanged


def test_the_heads_learn_through_the_policy_loss():
    """A training batch with maps reaches the heads' weights; per-frame features at acting time
    equal the features the loss computes over a window."""
    model = _tiny_model()
    rows, rng = 40, np.random.default_rng(0)
    maps = {c: rng.normal(size=(rows, 4, 3, 3)).astype(np.float16) for c in ("overhead", "front")}
    low = rng.normal(size=(rows, 2)).astype(np.float32)
    centers = np.array([[0.0, 0.0], [0.01, 0.0], [0.0, 0.01]], np.float32)
    sampler = WindowSampler(low, rng.normal(0, 0.01, (rows, 2)).astype(np.float32), np.array([0, 20]),
                            np.array([20, 20]), 2, 2, ObservationProcessor(Normalizer.fit(low)), centers, maps=maps)  # fmt: skip
    batch = sampler.batch(torch.arange(4))
    assert batch.obs_maps["overhead"].shape == (4, 2, 4, 3, 3) and batch.goal_maps["front"].shape == (
        4,
        2,
        4,
        3,
        3,
    )
    loss = model.losses(batch, torch.as_tensor(centers))["loss"]
    loss.backward()
    assert model.keypoint_heads["overhead"].project.weight.grad.abs().sum() > 0
    model.eval()
    window = model.observation_features(batch.obs_maps, batch.obs)
    frame = model.observation_features({c: m[:, 1] for c, m in batch.obs_maps.items()}, batch.obs[:, 1])
    torch.testing.assert_close(window[:, 1], frame)


def test_a_config_whose_sizes_disagree_is_refused():
    with pytest.raises(ValueError, match="obs_dim"):
        KeypointCBeTConfig(
            obs_dim=10, action_dim=2, cameras=["overhead"], map_shape=[4, 3, 3], keypoints=3, low_dim=2
        )
    with pytest.raises(ValueError, match="map_shape"):
        KeypointCBeTConfig(
            obs_dim=8, action_dim=2, cameras=["overhead"], map_shape=[4, 3], keypoints=3, low_dim=2
        )


@pytest.mark.slow
def test_reconstruction_pretraining_trains_the_head_through_its_keypoints():
    """A bright cell at a random place in each map and a thumbnail showing the same place: the
    autoencoder's loss falls, and only the keypoints reach the decoder, so the head is what moved."""
    from cbet_pipeline.models.keypoints import pretrain_by_reconstruction

    torch.manual_seed(0)
    n = 256
    cells = torch.randint(0, 16, (n,))
    maps = torch.zeros(n, 2, 4, 4)
    maps[torch.arange(n), 0, cells // 4, cells % 4] = 4.0
    thumbnails = torch.zeros(n, 3, 4, 4)
    thumbnails[torch.arange(n), :, cells // 4, cells % 4] = 1.0
    head = SpatialSoftmax(2, 4, 4, keypoints=2)
    before = head.project.weight.detach().clone()
    losses = pretrain_by_reconstruction(head, maps, thumbnails, steps=300, lr=1e-2,
                                        generator=torch.Generator().manual_seed(0))  # fmt: skip
    assert len(losses) == 300 and losses[-1] < 0.8 * losses[0]
    assert not torch.equal(head.project.weight, before)
    with pytest.raises(ValueError, match="thumbnails"):
        pretrain_by_reconstruction(head, maps, thumbnails[:3], steps=1)


def test_a_trainable_layer4_reads_layer3_maps_and_learns_slower_with_frozen_statistics():
    """Item 4: layer3 maps [256, 6, 6] through a trainable layer4 to heads on its [512, 3, 3]
    output; its BatchNorm stays in eval mode while the policy trains; its parameters get the
    scaled learning rate; a config whose maps do not fit the stage is refused."""
    from cbet_pipeline.models.training import TrainConfig, make_optimizer

    torch.manual_seed(0)
    config = KeypointCBeTConfig.for_maps(["overhead"], [256, 6, 6], low_dim=2, action_dim=2, n_bins=3, window=1,
                                         goal_length=1, n_layer=1, n_head=1, n_embd=8, keypoints=2,
                                         trainable_stage="layer4", stage_lr_scale=0.1, map_shift=0.5)  # fmt: skip
    model = KeypointCBeT(config).train()
    assert config.head_shape == [512, 3, 3]
    assert not any(m.training for m in model.stages["overhead"].modules())
    maps = {"overhead": torch.rand(3, 256, 6, 6)}
    out = model.observation_features(maps, torch.zeros(3, 2))
    out.sum().backward()
    assert out.shape == (3, 2 * 2 + 2) and model.stages["overhead"][1].conv2.weight.grad.abs().sum() > 0
    model.eval()  # deterministic without the training-time shift
    torch.testing.assert_close(model.observation_features(maps, torch.zeros(3, 2)),
                               model.observation_features(maps, torch.zeros(3, 2)), rtol=0, atol=0)  # fmt: skip
    groups = make_optimizer(model, TrainConfig(lr=1.0)).param_groups
    stage_ids = {id(p) for p in model.stages.parameters()}
    for group in groups:
        in_stage = {id(p) in stage_ids for p in group["params"]}
        assert in_stage == {group["lr_scale"] == 0.1}
    with pytest.raises(ValueError, match="256-channel"):
        KeypointCBeTConfig.for_maps(["overhead"], [512, 3, 3], low_dim=2, action_dim=2, keypoints=2,
                                    trainable_stage="layer4")  # fmt: skip


@pytest.mark.parametrize("shift", [0.5, 1.0])
def test_shifted_maps_move_content_by_at_most_the_shift(shift):
    """The cache's random shift: a peak's centre of mass moves by no more than `shift` cells,
    and with no shift the maps are unchanged."""
    from cbet_pipeline.models.keypoint_cbet import shifted_maps

    torch.manual_seed(0)
    maps = torch.zeros(64, 1, 8, 8)
    maps[:, 0, 4, 3] = 1.0
    torch.testing.assert_close(shifted_maps(maps, 0.0), maps)
    moved = shifted_maps(maps, shift)[:, 0]
    cells = torch.arange(8, dtype=torch.float32)
    mass = moved.sum(dim=(1, 2))
    x = (moved.sum(dim=1) * cells).sum(dim=1) / mass
    y = (moved.sum(dim=2) * cells).sum(dim=1) / mass
    assert ((x - 3).abs() <= shift + 1e-5).all() and ((y - 4).abs() <= shift + 1e-5).all()
    assert (x - 3).abs().max() > shift / 4  # it does move
