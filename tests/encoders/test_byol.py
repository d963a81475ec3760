import numpy as np
import pytest
import torch

from cbet_pipeline.encoders import (
    BYOL,
    BYOLConfig,
    embed_frames,
    make_augmentation,
    resnet18_backbone,
    target_momentum,
    to_float_images,
    two_views,
)


@pytest.fixture
def tiny():
    torch.manual_seed(0)
    config = BYOLConfig(image_size=32, projector_hidden=64, projection_dim=32, predictor_hidden=64)
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, size=(8, 32, 32, 3), dtype=np.uint8)
    return config, frames


def test_byol_steps_lower_the_loss_on_fixed_views(tiny):
    config, frames = tiny
    model = BYOL(config)
    model.train()
    v1, v2 = two_views(to_float_images(frames), make_augmentation(config))
    optimizer = torch.optim.SGD(model.online_parameters(), lr=0.05, momentum=0.9)
    with torch.no_grad():
        before = model.loss(v1, v2).item()
    for _ in range(5):
        loss = model.loss(v1, v2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        model.update_target(0.99)
    with torch.no_grad():
        after = model.loss(v1, v2).item()
    assert after < before


def test_target_gets_no_gradient_and_moves_as_the_ema(tiny):
    config, frames = tiny
    model = BYOL(config)
    v1, v2 = two_views(to_float_images(frames), make_augmentation(config))
    model.loss(v1, v2).backward()
    assert all(p.grad is None and not p.requires_grad for p in model.target_parameters())
    assert any(p.grad is not None for p in model.online_parameters())
    with torch.no_grad():
        for p in model.online_parameters():
            p.add_(0.1)
    old_target = [p.clone() for p in model.target_parameters()]
    online = [
        p.clone()
        for p in list(model.online_backbone.parameters()) + list(model.online_projector.parameters())
    ]
    model.update_target(0.9)
    for t_old, o, t_new in zip(old_target, online, model.target_parameters()):
        torch.testing.assert_close(t_new, 0.9 * t_old + 0.1 * o)


def test_momentum_schedule_rises_from_base_to_one():
    assert target_momentum(0, 100, 0.99) == pytest.approx(0.99)
    assert target_momentum(99, 100, 0.99) == pytest.approx(1.0)
    assert target_momentum(50, 100, 0.99) < target_momentum(60, 100, 0.99)


def test_embedding_is_deterministic_in_eval_mode(tiny):
    _, frames = tiny
    backbone = resnet18_backbone()
    a = embed_frames(backbone, frames, batch_size=3)
    b = embed_frames(backbone, frames, batch_size=8)
    assert a.shape == (8, 512) and a.dtype == np.float32
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5)


def test_views_differ_per_image_and_bad_frames_are_refused(tiny):
    config, frames = tiny
    same = np.repeat(frames[:1], 4, axis=0)
    v1, _ = two_views(to_float_images(same), make_augmentation(config))
    assert not torch.allclose(v1[0], v1[1])  # each image gets its own random augmentation
    with pytest.raises(ValueError, match="uint8"):
        to_float_images(frames.astype(np.float32))


def test_local_weights_file_is_checked(tmp_path):
    good = resnet18_backbone()
    torch.save(torchvision_state(good), tmp_path / "r18.pt")
    loaded = resnet18_backbone(tmp_path / "r18.pt")
    x = torch.rand(1, 3, 32, 32)
    good.eval(), loaded.eval()
    torch.testing.assert_close(good(x), loaded(x))
    with pytest.raises(FileNotFoundError):
        resnet18_backbone(tmp_path / "missing.pt")
    torch.save({"conv1.weight": torch.zeros(1)}, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="bad.pt"):
        resnet18_backbone(tmp_path / "bad.pt")


def torchvision_state(backbone):
    return {k: v for k, v in backbone.state_dict().items()}


def test_train_byol_runs_steps_and_moves_the_target(tiny):
    from cbet_pipeline.encoders import BYOLTrainConfig, train_byol

    config, frames = tiny
    model = BYOL(config)
    before = [p.clone() for p in model.target_parameters()]
    seen = []
    history = train_byol(
        model, frames, BYOLTrainConfig(steps=5, batch_size=4, lr=1e-3, log_every=2), on_record=seen.append
    )
    assert [r["step"] for r in history] == [2, 4, 5]
    assert seen == history
    assert all(np.isfinite(r["byol_loss"]) for r in history)
    assert history[-1]["momentum"] == pytest.approx(1.0)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.target_parameters()))
    assert not model.training
    with pytest.raises(ValueError, match="at least 2"):
        train_byol(model, frames[:1], BYOLTrainConfig(steps=1))


@pytest.mark.parametrize("precision", ["float32", "bfloat16"])
def test_saved_encoder_embeds_exactly_as_before(tiny, tmp_path, precision):
    from cbet_pipeline.encoders import load_encoder, save_encoder

    config, frames = tiny
    config = BYOLConfig(**{**config.to_dict(), "precision": precision})
    model = BYOL(config)
    model.eval()
    expected = embed_frames(model.online_backbone, frames, precision=precision)
    save_encoder(model.online_backbone, config, tmp_path / "enc", metadata={"camera": "overhead"})
    backbone, loaded_config, metadata = load_encoder(tmp_path / "enc")
    assert loaded_config == config and metadata == {"camera": "overhead"}
    np.testing.assert_array_equal(embed_frames(backbone, frames, precision=precision), expected)
    (tmp_path / "enc" / "backbone.pt").write_bytes(b"not a state dict")
    with pytest.raises(ValueError, match="backbone.pt"):
        load_encoder(tmp_path / "enc")


def test_shift_augmentation_keeps_every_pixel_within_its_shift_bound():
    """The position-preserving preset moves content by at most `shift_pixels`, never rescales it."""
    config = BYOLConfig(image_size=32, augmentation="shift", shift_pixels=3)
    augment = make_augmentation(config)
    torch.manual_seed(0)
    for row, col in [(5, 7), (16, 16), (28, 3)]:
        image = torch.zeros(3, 32, 32)
        image[:, row, col] = 1.0  # one bright pixel on black
        moved = set()
        for _ in range(40):
            view = augment(image).sum(0)
            r, c = divmod(int(view.argmax()), 32)
            assert abs(r - row) <= 3 and abs(c - col) <= 3, (row, col, r, c)
            assert int((view > view.min() + 1e-3).sum()) == 1  # no blur, no resize: still one pixel
            moved.add((r, c))
        assert len(moved) > 1  # it does shift


def test_unknown_augmentation_is_refused():
    with pytest.raises(ValueError, match="augmentation must be one of"):
        BYOLConfig(augmentation="crops")
