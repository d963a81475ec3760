"""The visual observation on real recordings: encoders fitted, every frame embedded, the
features table checked against the steps table, the diagnostic, and a visual policy acting
in the simulator from rendered frames."""

from __future__ import annotations

import shutil

import numpy as np
import pyarrow as pa
import pytest
import torch

from cbet_pipeline.data import IngestConfig, ingest_recordings
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.encoders.byol import BYOLConfig, BYOLTrainConfig
from cbet_pipeline.encoders.diagnostic import DiagnosticConfig, neighbour_agreement
from cbet_pipeline.encoders.features import (
    VisualEncoder,
    VisualObservationConfig,
    embed_steps,
    observation_matrix,
    proprio_features,
)
from cbet_pipeline.encoders.fit import diagnose_features, fit_visual_encoder
from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.fitting import TrainingRecipe, fit_visual_policy
from cbet_pipeline.policy import VisualPolicy

BLOCKPUSH = dataset_description("blockpush")

SMALL_BYOL = BYOLConfig(projector_hidden=32, projection_dim=16, predictor_hidden=32, precision="float32")


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    raw = tmp_path_factory.mktemp("visual") / "raw"
    collect_play_dataset(raw, CollectConfig(num_episodes=4, workers=1, camera_size=32))
    # 0, 2 held out
    result = ingest_recordings(raw, IngestConfig(workers=1, validation_fraction=0.5, split_seed=9))
    assert set(result.episodes.column("split").to_pylist()) == {"train", "validation"}
    return raw, result.steps, result.episodes


@pytest.fixture(scope="module")
def encoder(recordings):
    raw, steps, episodes = recordings
    # 4x4 at 32 px
    config = VisualObservationConfig(proprio_repeat=3, embed_batch_size=64, map_stage="layer2")
    encoder, history, metrics = fit_visual_encoder(
        steps,
        episodes,
        raw,
        config,
        SMALL_BYOL,
        BYOLTrainConfig(steps=2, batch_size=8, log_every=1),
        max_frames=40,
    )
    assert set(history) == {"overhead", "front"} and all(len(h) == 2 for h in history.values())
    assert metrics["overhead.byol_frames"] == 40 and metrics["front.byol_images_per_s"] > 0
    assert encoder.byol_configs["overhead"].image_size == 32  # views keep the recorded frame size
    return encoder


@pytest.fixture(scope="module")
def embedded(recordings, encoder):
    """(features table, feature maps) of every recorded step."""
    raw, steps, _ = recordings
    return embed_steps(steps, raw, encoder)


def test_proprio_is_sin_cos_repeated():
    states = np.zeros((2, 16), np.float32)
    states[:, 6], states[:, 7] = [0.3, -0.1], [0.5, 0.2]
    p = proprio_features(states, (6, 7), repeat=3)
    assert p.shape == (2, 12)
    np.testing.assert_allclose(p[:, :4], np.c_[np.sin(states[:, 6:8]), np.cos(states[:, 6:8])], rtol=1e-6)
    np.testing.assert_array_equal(p[:, 4:8], p[:, :4])
    assert VisualObservationConfig(proprio_repeat=256).obs_dim == 2 * 512 + 1024


def test_a_linear_proprio_reading_is_taken_as_it_is():
    """A speed is no angle: (sin, cos) of 9-13 m/s would wrap around; `linear` keeps the value."""
    states = np.zeros((3, 10), np.float32)
    states[:, 3] = [9.0, 11.5, 13.0]
    p = proprio_features(states, (3,), repeat=4, encoding="linear")
    np.testing.assert_array_equal(p, np.tile(states[:, [3]], (1, 4)))
    config = VisualObservationConfig(cameras=("topdown",), proprio_indices=(3,), proprio_repeat=32,
                                     proprio_encoding="linear", map_stage=None)  # fmt: skip
    assert (config.proprio_width, config.obs_dim) == (1, 512 + 32)
    assert VisualObservationConfig.from_dict(config.to_dict()) == config
    legacy = {k: v for k, v in config.to_dict().items() if k != "proprio_encoding"}  # saved before the field
    assert VisualObservationConfig.from_dict(legacy).proprio_encoding == "angle"
    with pytest.raises(ValueError, match="proprio_encoding must be one of"):
        VisualObservationConfig(proprio_encoding="log")


def test_features_table_matches_the_steps_and_is_deterministic(recordings, encoder, embedded, tmp_path):
    raw, steps, episodes = recordings
    features, maps = embedded
    assert features.num_rows == steps.num_rows
    emb = column_to_numpy(features, "overhead_embedding")
    assert emb.shape == (steps.num_rows, 512) and np.isfinite(emb).all()
    again, again_maps = embed_steps(steps, raw, encoder)
    np.testing.assert_array_equal(column_to_numpy(again, "overhead_embedding"), emb)
    np.testing.assert_array_equal(again_maps.maps["front"], maps.maps["front"])
    assert maps.shape("overhead") == (128, 4, 4) and maps.maps["overhead"].dtype == np.float16
    obs = observation_matrix(features, steps, encoder.config)
    assert obs.shape == (steps.num_rows, encoder.obs_dim)
    # the stored embedding is what the encoder gives the same frame at run time
    from cbet_pipeline.data.frames import load_camera_frames

    frames = {c: load_camera_frames(steps.slice(0, 5), raw, c) for c in encoder.cameras}
    np.testing.assert_allclose(
        encoder.encode(frames, column_to_numpy(steps, "state")[:5]), obs[:5], rtol=1e-5, atol=1e-6
    )
    # saved and loaded, the encoder embeds identically
    loaded = VisualEncoder.load(encoder.save(tmp_path / "enc"))
    np.testing.assert_array_equal(
        loaded.embed("front", frames["front"]), encoder.embed("front", frames["front"])
    )

    with pytest.raises(ValueError, match="rows"):
        observation_matrix(features.slice(1), steps, encoder.config)
    shuffled = features.set_column(
        1, "frame_index", pa.array(np.roll(features.column("frame_index").to_numpy(), 1))
    )
    with pytest.raises(ValueError, match="frame_index"):
        observation_matrix(shuffled, steps, encoder.config)


def test_a_missing_camera_is_a_clear_error(recordings, encoder, tmp_path):
    raw, steps, episodes = recordings
    with pytest.raises(KeyError, match="no camera 'front'"):
        embed_steps(steps.drop_columns(["front_video"]), raw, encoder)
    damaged = tmp_path / "raw"
    shutil.copytree(raw, damaged)
    victim = damaged / "episode_000001" / "front.mp4"
    victim.unlink()
    with pytest.raises(FileNotFoundError, match=r"episode_000001/front.mp4.*camera 'front' is missing"):
        embed_steps(steps, damaged, encoder)
    with pytest.raises(FileNotFoundError, match="front.mp4"):
        fit_visual_encoder(steps, episodes, damaged, encoder.config, SMALL_BYOL,
                           BYOLTrainConfig(steps=1, batch_size=4), max_frames=10_000)  # fmt: skip


def test_diagnostic_tells_an_informative_embedding_from_noise():
    rng = np.random.default_rng(0)
    # 20 scenes, each seen 20 times with 5 mm of jitter; in 5 of them block 0 sits in target 0
    scenes = np.zeros((20, 16), np.float32)
    scenes[:, [0, 1, 3, 4]] = rng.uniform(-0.3, 0.3, size=(20, 4))
    scenes[:, 10:12], scenes[:, 13:15] = [0.1, 0.2], [-0.1, 0.2]
    scenes[:5, 0:2] = [0.1, 0.2]
    states = np.repeat(scenes, 20, axis=0)
    states[:, [0, 1, 3, 4]] += rng.normal(scale=0.005, size=(400, 4))
    order = rng.permutation(400)
    states = states[order]
    config = DiagnosticConfig(neighbours=3, position_tolerance=0.05)
    informative = np.eye(20)[np.repeat(np.arange(20), 20)[order]] + rng.normal(scale=0.05, size=(400, 20))
    good = neighbour_agreement(
        BLOCKPUSH, informative[:50], states[:50], informative[50:], states[50:], config
    )
    noise = rng.normal(size=(400, 8))
    bad = neighbour_agreement(BLOCKPUSH, noise[:50], states[:50], noise[50:], states[50:], config)
    assert good["nn_in_target_agreement"] > 0.9 > bad["nn_in_target_agreement"]
    assert good["nn_agreement"] > bad["nn_agreement"] + 0.3
    assert abs(bad["nn_agreement"] - bad["random_agreement"]) < 0.15
    from cbet_pipeline.encoders.diagnostic import position_probe_error

    xy = states[:, [0, 1, 3, 4]]
    exact = position_probe_error(BLOCKPUSH.probe_dims, np.c_[xy, rng.normal(size=(400, 3))][:300], states[:300],
                                 np.c_[xy, rng.normal(size=(400, 3))][300:], states[300:], ridge=1e-6)  # fmt: skip
    assert exact["probe_block_xy_mae_m"] < 1e-3 < exact["baseline_block_xy_mae_m"]
    blind = position_probe_error(BLOCKPUSH.probe_dims, noise[:300], states[:300], noise[300:], states[300:])
    assert blind["probe_block_xy_mae_m"] > 0.5 * blind["baseline_block_xy_mae_m"]
    # a known example: one query, its neighbours are itself, a moved copy and a frame in another state
    q = states[:1]
    moved = q.copy()
    moved[0, 3] += 0.2
    other = q.copy()
    other[0, 0:2] = [0.5, 0.5]
    db_states = np.concatenate([q, moved, other])
    small = DiagnosticConfig(neighbours=3, position_tolerance=0.05)
    result = neighbour_agreement(BLOCKPUSH, np.eye(3)[:1], q, np.eye(3), db_states, small)
    assert result["nn_in_target_agreement"] == pytest.approx(2 / 3)
    assert result["nn_position_agreement"] == pytest.approx(1 / 3)
    each = [result[f"nn_{name}_agreement"] for name in BLOCKPUSH.outcome_names]  # outcome by outcome
    assert min(each) >= result["nn_in_target_agreement"]


def test_diagnostic_on_the_features_table(recordings, encoder, embedded):
    raw, steps, episodes = recordings
    features, _ = embedded
    results = diagnose_features(
        BLOCKPUSH, features, steps, episodes, encoder.cameras, DiagnosticConfig(queries=30, database=100)
    )
    assert set(results) == {"overhead", "front", "all cameras"}
    for r in results.values():
        assert all(0.0 <= v <= 1.0 for v in r.values())


def test_visual_policy_acts_from_rendered_frames(recordings, encoder, embedded, tmp_path):
    from cbet_pipeline.evaluation.goals import build_goal_set
    from cbet_pipeline.evaluation.rollout import run_rollouts
    from cbet_pipeline.evaluation.run import goal_rows_of
    from cbet_pipeline.models.cbet import CBeT, CBeTConfig
    from cbet_pipeline.policy import Policy, VisualPolicy, load_policy

    raw, steps, episodes = recordings
    features, _ = embedded
    obs = observation_matrix(features, steps, encoder.config)
    torch.manual_seed(0)
    config = CBeTConfig(obs_dim=encoder.obs_dim, action_dim=2, n_bins=4, window=2, goal_length=2,
                        n_layer=1, n_head=1, n_embd=8)  # fmt: skip
    from cbet_pipeline.data.windows import Normalizer

    policy = VisualPolicy(
        Policy(CBeT(config), Normalizer.fit(obs), np.zeros((4, 2), np.float32), seed=0), encoder
    )
    with pytest.raises(ValueError, match="camera frames"):
        policy.act_batch(np.zeros((1, 16), np.float32), None)

    goal_set = build_goal_set(steps, episodes, BLOCKPUSH, "validation", 1, goal_length=2)
    goal_obs = goal_rows_of(goal_set, episodes, obs)
    assert goal_obs.shape == (1, 2, encoder.obs_dim)
    seen = []
    original = policy.encode

    def spy(images, states):
        seen.append({c: v.shape for c, v in images.items()})
        return original(images, states)

    policy.encode = spy
    result = run_rollouts(policy, goal_set, BLOCKPUSH, rollouts_per_goal=2, max_steps=3, workers=1, camera_size=32,
                          goal_observations=goal_obs, progress=False)  # fmt: skip
    assert result.num_rollouts == 2 and len(seen) == 3
    assert seen[0] == {"overhead": (2, 32, 32, 3), "front": (2, 32, 32, 3)}

    loaded = load_policy(VisualPolicy(policy.policy, encoder).save(tmp_path / "visual_policy"))
    assert isinstance(loaded, VisualPolicy) and loaded.cameras == ("overhead", "front")
    rng = np.random.default_rng(0)
    images = {c: rng.integers(0, 256, (1, 32, 32, 3), dtype=np.uint8) for c in loaded.cameras}
    state = np.zeros((1, 16), np.float32)
    for p in (policy, loaded):
        p.seed(0)
        p.reset(1)
    np.testing.assert_array_equal(loaded.act_batch(state, goal_obs[:1], images=images),
                                  policy.act_batch(state, goal_obs[:1], images=images))  # fmt: skip


def _blocks_and_targets_scrambled(states: np.ndarray, proprio: tuple[int, ...], seed: int) -> np.ndarray:
    """The same states with every dimension but the proprioception replaced by noise."""
    noisy = np.random.default_rng(seed).normal(size=states.shape).astype(np.float32)
    noisy[:, list(proprio)] = states[:, list(proprio)]
    return noisy


def _assert_same_actions(
    policy, images: dict, goals: np.ndarray, states: np.ndarray, scrambled: np.ndarray
) -> None:
    """Step by step through the frames under a fixed seed, the actions do not depend on the
    block and target dimensions of the states passed beside the images."""
    actions = []
    for s in (states, scrambled):
        policy.seed(0)
        policy.reset(1)
        actions.append([policy.act_batch(s[i : i + 1], goals, images={c: v[i : i + 1] for c, v in images.items()})
                        for i in range(len(s))])  # fmt: skip
    np.testing.assert_array_equal(np.asarray(actions[0]), np.asarray(actions[1]))


def test_the_visual_policy_never_sees_the_simulator_state(recordings, encoder):
    """No leak: with the images fixed, scrambling the block and target dimensions of the state
    changes neither the encoded goal nor the actions (only the effector position is read)."""
    from cbet_pipeline.data.windows import Normalizer
    from cbet_pipeline.models.cbet import CBeT, CBeTConfig
    from cbet_pipeline.policy import Policy, VisualPolicy

    raw, steps, _ = recordings
    from cbet_pipeline.data.frames import load_camera_frames

    rows = steps.slice(3, 4)
    images = {c: load_camera_frames(rows, raw, c) for c in encoder.cameras}
    states = column_to_numpy(rows, "state")
    scrambled = _blocks_and_targets_scrambled(states, encoder.config.proprio_indices, seed=1)
    assert not np.allclose(scrambled, states)
    np.testing.assert_array_equal(encoder.encode(images, scrambled), encoder.encode(images, states))

    torch.manual_seed(0)
    config = CBeTConfig(obs_dim=encoder.obs_dim, action_dim=2, n_bins=4, window=2, goal_length=2,
                        n_layer=1, n_head=1, n_embd=8)  # fmt: skip
    obs = encoder.encode(images, states)
    policy = VisualPolicy(Policy(CBeT(config), Normalizer.fit(obs), np.eye(4, 2, dtype=np.float32)), encoder)
    goals = encoder.encode(images, scrambled)[:2][None]  # [1, G, D]: two encoded goal frames
    _assert_same_actions(policy, images, goals, states, scrambled)


def test_visual_training_inputs_ignore_the_block_and_target_columns(recordings, encoder, embedded):
    """The observations C-BeT trains on (and its goals, rows of the same matrix) are unchanged
    when the steps table's block and target state columns are overwritten with noise."""
    from cbet_pipeline.data.tables import fixed_size_list

    raw, steps, _ = recordings
    features, _ = embedded
    states = column_to_numpy(steps, "state")
    noisy = steps.set_column(steps.column_names.index("state"), "state",
                             fixed_size_list(_blocks_and_targets_scrambled(states, encoder.config.proprio_indices, 2)))  # fmt: skip
    np.testing.assert_array_equal(observation_matrix(features, noisy, encoder.config),
                                  observation_matrix(features, steps, encoder.config))  # fmt: skip


# ------------------------------------------------------------ keypoint visual policy
@pytest.fixture(scope="module")
def keypoint_policy(recordings, encoder, embedded):
    """A keypoint C-BeT trained for two epochs on the recorded frames' layer2 maps, as the
    train_visual stage fits one: heads pretrained first, trained keypoints read out after."""
    raw, steps, episodes = recordings
    features, maps = embedded
    centers = np.array([[0.0, 0.0], [0.01, 0.0], [0.0, 0.01], [-0.01, 0.0]], np.float32)
    recipe = TrainingRecipe(model={"window": 2, "goal_length": 2, "n_layer": 1, "n_head": 1, "n_embd": 8, "keypoints": 4},
                            optimization={"epochs": 2, "batch_size": 16, "validation_batches": 1},
                            architecture="keypoint_cbet")  # fmt: skip
    fitted = fit_visual_policy(recipe, BLOCKPUSH, steps, episodes, centers, features, maps, encoder, raw,
                               head_pretraining_steps=2)  # fmt: skip
    assert isinstance(fitted.policy, VisualPolicy) and fitted.policy.reads_maps
    readout = {f"keypoints.{c}.probe_block_xy_mae_m" for c in [*encoder.cameras, "all_cameras"]}
    assert set(fitted.diagnostics) == readout and all(np.isfinite(v) for v in fitted.diagnostics.values())
    assert readout <= set(fitted.metrics())
    return fitted.policy


def test_recorded_observations_are_what_encode_gives_the_same_frames(recordings, keypoint_policy, embedded):
    from cbet_pipeline.data.frames import load_camera_frames

    raw, steps, _ = recordings
    features, maps = embedded
    observations = keypoint_policy.observations_of(features, steps, maps)
    assert (
        observations.shape == (steps.num_rows, 2 * 2 * 4 + 4 * 3) == (steps.num_rows, keypoint_policy.obs_dim)
    )
    rows = steps.slice(10, 6)
    frames = {c: load_camera_frames(rows, raw, c) for c in keypoint_policy.cameras}
    np.testing.assert_allclose(keypoint_policy.encode(frames, column_to_numpy(rows, "state")), observations[10:16],
                               rtol=1e-4, atol=1e-4)  # fmt: skip
    with pytest.raises(ValueError, match="feature maps"):
        keypoint_policy.observations_of(features, steps, None)


def test_a_saved_keypoint_policy_acts_identically(recordings, keypoint_policy, tmp_path):
    from cbet_pipeline.policy import VisualPolicy, load_policy

    loaded = load_policy(keypoint_policy.save(tmp_path / "keypoint_policy"))
    assert isinstance(loaded, VisualPolicy) and loaded.reads_maps
    rng = np.random.default_rng(3)
    images = [
        {c: rng.integers(0, 256, (2, 32, 32, 3), dtype=np.uint8) for c in loaded.cameras} for _ in range(3)
    ]
    states = rng.normal(size=(2, 16)).astype(np.float32)
    goals = keypoint_policy.encode(images[0], states)
    actions = []
    for p in (keypoint_policy, loaded):
        p.seed(5)
        p.reset(2)
        actions.append([p.act_batch(states, goals, images=step) for step in images])
    np.testing.assert_array_equal(np.asarray(actions[0]), np.asarray(actions[1]))


def test_the_keypoint_policy_never_sees_the_simulator_state(recordings, keypoint_policy):
    """No leak, item 7 (a): with the images fixed, scrambled block and target dimensions leave
    the encoded goals and the actions unchanged."""
    from cbet_pipeline.data.frames import load_camera_frames

    raw, steps, _ = recordings
    rows = steps.slice(3, 4)
    images = {c: load_camera_frames(rows, raw, c) for c in keypoint_policy.cameras}
    states = column_to_numpy(rows, "state")
    scrambled = _blocks_and_targets_scrambled(states, keypoint_policy.encoder.config.proprio_indices, seed=4)
    goals = keypoint_policy.encode(images, states)[:2][None]
    np.testing.assert_array_equal(keypoint_policy.encode(images, scrambled)[:2][None], goals)
    _assert_same_actions(keypoint_policy, images, goals, states, scrambled)


def test_keypoint_training_inputs_ignore_the_block_and_target_columns(recordings, encoder, embedded):
    """No leak, item 7 (b): the maps come from the frames alone and the proprio part from the
    effector columns alone, so noise in the block and target columns changes neither."""
    from cbet_pipeline.data.tables import fixed_size_list
    from cbet_pipeline.encoders.features import proprio_matrix

    raw, steps, _ = recordings
    features, maps = embedded
    states = column_to_numpy(steps, "state")
    noisy = steps.set_column(steps.column_names.index("state"), "state",
                             fixed_size_list(_blocks_and_targets_scrambled(states, encoder.config.proprio_indices, 5)))  # fmt: skip
    noisy_features, noisy_maps = embed_steps(noisy, raw, encoder)
    for camera in encoder.cameras:
        np.testing.assert_array_equal(noisy_maps.maps[camera], maps.maps[camera])
    np.testing.assert_array_equal(proprio_matrix(noisy_features, noisy, encoder.config),
                                  proprio_matrix(features, steps, encoder.config))  # fmt: skip


def test_a_shifted_frame_moves_the_trained_keypoints_the_same_way(recordings, encoder):
    """A keypoint head trained to place the pusher (from real overhead frames' layer2 maps):
    frames shifted right (left) by 8 pixels, one layer2 cell, move the pusher it reads out
    along +x (-x), and less along y.

    The trained keypoints are peaky (they snap to single cells), so single keypoints jump
    rather than glide; the read-out through all of them is what follows the content."""
    from cbet_pipeline.data.frames import load_camera_frames
    from cbet_pipeline.models.keypoints import SpatialSoftmax

    raw, steps, _ = recordings
    frames = load_camera_frames(steps, raw, "overhead")
    effector = torch.as_tensor(column_to_numpy(steps, "state")[:, 6:8])
    effector = (effector - effector.mean(0)) / effector.std(0)

    def maps_of(images: np.ndarray) -> torch.Tensor:
        return encoder.feature_maps({"overhead": images, "front": images})["overhead"]

    torch.manual_seed(0)
    head = SpatialSoftmax(128, 4, 4, keypoints=8)
    readout = torch.nn.Linear(16, 2)
    optimizer = torch.optim.Adam([*head.parameters(), *readout.parameters()], lr=1e-2)
    maps = maps_of(frames)
    for _ in range(300):
        loss = torch.nn.functional.mse_loss(readout(head(maps)), effector)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    head.eval()

    k = 8
    padded = np.pad(frames, ((0, 0), (0, 0), (k, k), (0, 0)), mode="edge")
    with torch.no_grad():
        base = readout(head(maps))
        right = readout(head(maps_of(np.ascontiguousarray(padded[:, :, :32])))) - base  # content k px right
        left = readout(head(maps_of(np.ascontiguousarray(padded[:, :, 2 * k :])))) - base  # content k px left
    (dx_right, dy_right), (dx_left, dy_left) = right.mean(0).tolist(), left.mean(0).tolist()
    assert dx_right > 0.5 and dx_right > abs(dy_right), (dx_right, dy_right)  # in pusher-position stds
    assert dx_left < -0.5 and -dx_left > abs(dy_left), (dx_left, dy_left)


def test_feature_maps_round_trip_and_damage_is_named(embedded, recordings, tmp_path):
    from cbet_pipeline.encoders.features import FeatureMaps, FeatureMapsError

    _, steps, _ = recordings
    _, maps = embedded
    folder = maps.save(tmp_path / "maps")
    loaded = FeatureMaps.load(folder)
    assert loaded.stage == "layer2" and loaded.cameras == ("overhead", "front")
    np.testing.assert_array_equal(loaded.maps["front"], maps.maps["front"])
    loaded.check_rows(steps)
    with pytest.raises(FeatureMapsError, match="rows"):
        loaded.check_rows(steps.slice(1))
    victim = folder / "front.npy"
    data = bytearray(victim.read_bytes())
    data[-1] ^= 0xFF
    victim.write_bytes(bytes(data))
    with pytest.raises(FeatureMapsError, match=r"front\.npy: does not match the manifest"):
        FeatureMaps.load(folder)
    (folder / "feature_maps.json").write_text("{")
    with pytest.raises(FeatureMapsError, match="feature_maps.json"):
        FeatureMaps.load(folder)


def test_evaluating_a_visual_policy_at_another_frame_size_is_refused(recordings, keypoint_policy):
    _, steps, episodes = recordings
    with pytest.raises(ValueError, match=r"camera_size 96 differs from the encoders' frames \[32\]"):
        evaluate_goal_conditioned(keypoint_policy, BLOCKPUSH, steps, episodes, EvaluateConfig(camera_size=96))
