"""Can the embeddings tell object states apart? (paper section 5.4)

The paper's real-robot knob task failed because frames with the knob turned and not turned
embedded alike. This checks the same thing here: for held-out frames, look up their nearest
training frames in embedding space (cosine) and ask whether the neighbours agree with the
query on each block's in-target status (which target each block is in, or none) and on
the blocks' positions (every block within `position_tolerance`). A random choice of
neighbours is the baseline: an embedding that knows nothing scores like it. Beside it, a
linear read-out of the blocks' positions says how precisely (in metres) the embedding
places them, against predicting the mean position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn as nn

from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.models.keypoints import SpatialSoftmax
from cbet_pipeline.seeding import seed_everything


@dataclass(frozen=True)
class DiagnosticConfig:
    queries: int = 1000  # held-out frames looked up
    database: int = 20000  # training frames searched
    neighbours: int = 5
    position_tolerance: float = 0.05  # metres, for each block's xy
    seed: int = 0
    keypoint_steps: int = 3000  # training steps of the keypoint read-out of the feature maps
    keypoints: int = 32


def _agreement(
    task: DatasetDescription, query_states: np.ndarray, neighbour_states: np.ndarray, tolerance: float
) -> dict[str, float]:
    """query_states [Q, S], neighbour_states [Q, K, S] -> agreement fractions over all Q x K pairs:
    the same outcome (block push: in-target status), every probed xy pair within `tolerance`,
    and each outcome column on its own (`<outcome>_agreement`)."""
    q_out = np.asarray(task.outcomes(query_states))[:, None, :]  # [Q, 1, A]
    n_out = np.asarray(task.outcomes(neighbour_states.reshape(-1, neighbour_states.shape[-1])))
    n_out = n_out.reshape(*neighbour_states.shape[:2], -1)
    status = (q_out == n_out).all(axis=-1)
    dims = list(task.probe_dims)
    k = task.probe_point_size  # block push: the xy of each block
    q_xy = query_states[:, None, dims].reshape(len(query_states), 1, -1, k)
    n_xy = neighbour_states[..., dims].reshape(*neighbour_states.shape[:2], -1, k)
    position = (np.linalg.norm(q_xy - n_xy, axis=-1) <= tolerance).all(axis=-1)
    # and outcome by outcome (the kitchen: each task's state, the paper's failure analysis)
    each = {
        f"{name}_agreement": float((q_out[..., a] == n_out[..., a]).mean())
        for a, name in enumerate(task.outcome_names)
    }
    return {
        "in_target_agreement": float(status.mean()),
        "position_agreement": float(position.mean()),
        "agreement": float((status & position).mean()),
        **each,
    }


def neighbour_agreement(
    task: DatasetDescription,
    query_embeddings: np.ndarray,
    query_states: np.ndarray,
    database_embeddings: np.ndarray,
    database_states: np.ndarray,
    config: DiagnosticConfig,
) -> dict[str, float]:
    """Agreement of the k nearest neighbours, and of k random ones, with each query frame."""
    if len(query_embeddings) == 0 or len(database_embeddings) < config.neighbours:
        raise ValueError(
            f"need queries and at least {config.neighbours} database frames, "
            f"got {len(query_embeddings)} and {len(database_embeddings)}"
        )
    q = torch.nn.functional.normalize(torch.as_tensor(query_embeddings, dtype=torch.float32), dim=1)
    d = torch.nn.functional.normalize(torch.as_tensor(database_embeddings, dtype=torch.float32), dim=1)
    nearest = np.concatenate([
        torch.topk(q[i : i + 512] @ d.T, config.neighbours, dim=1).indices.numpy()
        for i in range(0, len(q), 512)
    ])  # fmt: skip
    rng = np.random.default_rng(config.seed + 1)
    random = rng.integers(0, len(d), size=nearest.shape)
    metrics = {
        f"nn_{k}": v
        for k, v in _agreement(
            task, query_states, database_states[nearest], config.position_tolerance
        ).items()
    }
    metrics.update(
        {
            f"random_{k}": v
            for k, v in _agreement(
                task, query_states, database_states[random], config.position_tolerance
            ).items()
        }
    )
    return metrics


@dataclass(frozen=True)
class BlockReadout:
    """A ridge-regression read-out of the probed state dims (`dims`; block push: the blocks'
    xy, 0, 1, 3, 4) from standardised embeddings; `readout(embeddings)` gives [N, len(dims)]."""

    mean: np.ndarray
    std: np.ndarray
    weights: np.ndarray
    target_mean: np.ndarray
    dims: tuple[int, ...]

    @classmethod
    def fit(
        cls, embeddings: np.ndarray, states: np.ndarray, dims: tuple[int, ...], ridge: float = 1.0
    ) -> BlockReadout:
        x = torch.as_tensor(embeddings, dtype=torch.float64)
        mean, std = x.mean(0), x.std(0).clamp_min(1e-6)
        x = (x - mean) / std
        y = torch.as_tensor(np.asarray(states)[:, list(dims)], dtype=torch.float64)
        y_mean = y.mean(0)
        w = torch.linalg.solve(x.T @ x + ridge * torch.eye(x.shape[1], dtype=x.dtype), x.T @ (y - y_mean))
        return cls(mean.numpy(), std.numpy(), w.numpy(), y_mean.numpy(), tuple(int(d) for d in dims))

    def __call__(self, embeddings: np.ndarray) -> np.ndarray:
        x = (np.asarray(embeddings, np.float64) - self.mean) / self.std
        return (x @ self.weights + self.target_mean).astype(np.float32)

    def error(self, embeddings: np.ndarray, states: np.ndarray) -> float:
        """Mean absolute error (metres) of the read-out against the states' block xy."""
        return float(np.abs(self(embeddings) - np.asarray(states, np.float64)[:, list(self.dims)]).mean())


def position_probe_error(
    probe_dims: tuple[int, ...],
    train_embeddings: np.ndarray,
    train_states: np.ndarray,
    query_embeddings: np.ndarray,
    query_states: np.ndarray,
    ridge: float = 1.0,
) -> dict[str, float]:
    """Mean absolute error (metres) of a `BlockReadout` fitted on training frames, measured on
    held-out ones: how precisely the embedding places the blocks. For scale: the state-based
    C-BeT given block positions with 3 mm of noise scores 0.66-0.76 on held-out goals, with 8.5 mm
    of read-out error 0.04 (`python -m studies.block_precision`)."""
    readout = BlockReadout.fit(train_embeddings, train_states, probe_dims, ridge)
    truth = np.asarray(query_states, np.float64)[:, list(probe_dims)]
    return {"probe_block_xy_mae_m": readout.error(query_embeddings, query_states),
            "baseline_block_xy_mae_m": float(np.abs(truth - readout.target_mean).mean())}  # fmt: skip


def sample_rows(mask: np.ndarray, count: int, seed: int) -> np.ndarray:
    """Up to `count` row indices where `mask` holds, sorted, drawn without replacement."""
    rows = np.flatnonzero(mask)
    if len(rows) > count:
        rows = np.sort(np.random.default_rng(seed).choice(rows, size=count, replace=False))
    return rows


def representation_diagnostic(
    task: DatasetDescription,
    embeddings: dict[str, np.ndarray],
    states: np.ndarray,
    is_validation: np.ndarray,
    config: DiagnosticConfig,
) -> dict[str, dict[str, float]]:
    """{embedding name: metrics}; `embeddings` holds [rows, D] arrays per camera (and any
    combination the caller adds), `states` the matching [rows, D] states of `task`."""
    queries = sample_rows(is_validation, config.queries, config.seed)
    database = sample_rows(~is_validation, config.database, config.seed + 2)
    if len(queries) == 0:
        raise ValueError("no held-out (validation) frames to query")
    results = {}
    for name, emb in embeddings.items():
        results[name] = neighbour_agreement(task, emb[queries], states[queries], emb[database], states[database],
                                            config)  # fmt: skip
        results[name].update(position_probe_error(task.probe_dims, emb[database], states[database], emb[queries],
                                                  states[queries]))  # fmt: skip
    return results


def keypoint_readout_error(
    probe_dims: tuple[int, ...], train_maps: np.ndarray, train_states: np.ndarray, query_maps: np.ndarray, query_states: np.ndarray,
    keypoints: int = 32, steps: int = 3000, batch_size: int = 256, seed: int = 0,
) -> float:  # fmt: skip
    """Held-out mean absolute error (metres) of the blocks' xy from a spatial-softmax keypoint
    head + linear layer trained on the maps [N, C, H, W] directly: the most a policy's keypoint
    head can get from these maps."""
    seed_everything(seed, torch.get_num_threads())
    train_xy = torch.as_tensor(np.asarray(train_states)[:, list(probe_dims)], dtype=torch.float32)
    query_xy = torch.as_tensor(np.asarray(query_states)[:, list(probe_dims)], dtype=torch.float32)
    mean, scale = train_xy.mean(0), train_xy.std(0).clamp_min(1e-6)
    head = nn.Sequential(
        SpatialSoftmax(*train_maps.shape[1:], keypoints), nn.Linear(2 * keypoints, train_xy.shape[1])
    )
    x_train, y_train = torch.as_tensor(train_maps), (train_xy - mean) / scale
    optimizer = torch.optim.AdamW(head.parameters(), lr=3e-3, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, max(steps, 1))
    generator = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        idx = torch.randint(len(x_train), (batch_size,), generator=generator)
        loss = nn.functional.smooth_l1_loss(head(x_train[idx].float()), y_train[idx], beta=0.05)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()
    head.eval()
    with torch.no_grad():
        predicted = torch.cat([head(torch.as_tensor(query_maps[i : i + 1024]).float())
                               for i in range(0, len(query_maps), 1024)]) * scale + mean  # fmt: skip
    return float((predicted - query_xy).abs().mean())


def spatial_diagnostic(
    task: DatasetDescription,
    maps: dict[str, np.ndarray],
    states: np.ndarray,
    is_validation: np.ndarray,
    config: DiagnosticConfig,
) -> dict[str, dict[str, float]]:
    """{camera: read-out errors of its feature maps [rows, C, H, W]}: a ridge read-out of the
    flattened map and a trained keypoint read-out, on the diagnostic's frames."""
    queries = sample_rows(is_validation, config.queries, config.seed)
    database = sample_rows(~is_validation, config.database, config.seed + 2)
    results = {}
    for camera, m in maps.items():
        flat_db, flat_q = m[database].reshape(len(database), -1), m[queries].reshape(len(queries), -1)
        ridge = position_probe_error(task.probe_dims, flat_db.astype(np.float32), states[database],
                                     flat_q.astype(np.float32), states[queries])["probe_block_xy_mae_m"]  # fmt: skip
        keypoint = keypoint_readout_error(task.probe_dims, m[database], states[database], m[queries], states[queries],
                                          config.keypoints, config.keypoint_steps, seed=config.seed)  # fmt: skip
        results[camera] = {"spatial_probe_block_xy_mae_m": ridge, "keypoint_probe_block_xy_mae_m": keypoint}
    return results


def observation_probe_errors(
    task: DatasetDescription, observations: np.ndarray, parts: dict[str, slice], states: np.ndarray, is_validation: np.ndarray,
    config: DiagnosticConfig,
) -> dict[str, float]:  # fmt: skip
    """{part: held-out block-xy error (metres) of a ridge read-out of observations[:, slice]}:
    how precisely a trained policy's own inputs (say, its keypoints per camera) place the blocks."""
    queries = sample_rows(is_validation, config.queries, config.seed)
    database = sample_rows(~is_validation, config.database, config.seed + 2)
    return {name: position_probe_error(task.probe_dims, observations[database, cut], states[database], observations[queries, cut],
                                       states[queries])["probe_block_xy_mae_m"] for name, cut in parts.items()}  # fmt: skip


def plot_diagnostic(results: dict[str, dict[str, float]], tolerance: float):
    """Grouped bars: nearest-neighbour agreement against the random baseline, per embedding."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [("in_target_agreement", "in-target status"), ("position_agreement", f"positions within {tolerance} m"),
             ("agreement", "both")]  # fmt: skip
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.6), sharey=True)
    names = list(results)
    x = np.arange(len(names))
    for ax, (key, title) in zip(axes, kinds):
        ax.bar(x - 0.2, [results[n][f"nn_{key}"] for n in names], 0.4, label="nearest neighbours")
        ax.bar(x + 0.2, [results[n][f"random_{key}"] for n in names], 0.4, label="random frames", color="0.7")
        ax.set_xticks(x, names)
        ax.set_title(title)
        ax.set_ylim(0, 1)
    axes[0].set_ylabel("fraction of neighbours that agree")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.suptitle("held-out frames: do their nearest training frames in embedding space share their state?")
    fig.tight_layout()
    return fig
