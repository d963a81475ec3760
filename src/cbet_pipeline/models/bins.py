"""k-means action bins (BeT): fitted on the training split's actions only."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from sklearn.cluster import KMeans

from cbet_pipeline.data.windows import nearest_bin
from cbet_pipeline.files import write_text_atomic


@dataclass(frozen=True)
class BinsConfig:
    """The `bins` parameters: `k` centres, k-means++ restarts `n_init`, `mirror_dims` (see
    `fit_action_bins`)."""

    k: int = 24
    seed: int = 0
    n_init: int = 4
    mirror_dims: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        for name in ("k", "n_init"):
            if getattr(self, name) < 1:
                raise ValueError(f"BinsConfig.{name} must be at least 1, got {getattr(self, name)}")


@dataclass
class ActionBins:
    centers: np.ndarray  # [K, A] float32
    inertia: float
    n_actions: int
    seed: int

    @property
    def k(self) -> int:
        return int(self.centers.shape[0])

    def assign(self, actions: np.ndarray) -> np.ndarray:
        """Nearest centre of each action ([N, A] -> [N])."""
        return nearest_bin(
            torch.as_tensor(np.asarray(actions, np.float32)), torch.as_tensor(self.centers)
        ).numpy()

    def to_dict(self) -> dict:
        return {
            "k": self.k,
            "centers": self.centers.tolist(),
            "inertia": self.inertia,
            "n_actions": self.n_actions,
            "seed": self.seed,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ActionBins:
        centers = np.asarray(d["centers"], dtype=np.float32)
        if centers.ndim != 2 or len(centers) != d.get("k", len(centers)):
            raise ValueError(f"bin centers must be [k, action_dim], got shape {centers.shape}")
        if not np.isfinite(centers).all():
            raise ValueError("bin centers hold non-finite values")
        return cls(centers, float(d["inertia"]), int(d["n_actions"]), int(d["seed"]))

    def save(self, path: str | Path) -> None:
        write_text_atomic(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> ActionBins:
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (KeyError, json.JSONDecodeError, ValueError) as err:
            raise ValueError(f"{path}: not a valid action-bins file ({err})") from err


def fit_action_bins(actions: np.ndarray, k: int, seed: int = 0, n_init: int = 4,
                    mirror_dims: tuple[int, ...] = ()) -> ActionBins:  # fmt: skip
    """k-means on `actions` [N, A]; give it the training split only.

    `mirror_dims`: for a task that is its own mirror image (a left and a right route), the
    k-means is fitted on the actions and on their copy with these dimensions negated, so that
    left and right turns get bins of the same resolution; k-means on one sample of each puts
    its centres where that sample happened to fall, finer on one side than on the other."""
    actions = np.asarray(actions, dtype=np.float32)
    if actions.ndim != 2 or len(actions) < k:
        raise ValueError(f"need at least k={k} actions of shape [N, A], got {actions.shape}")
    if not np.isfinite(actions).all():
        raise ValueError("actions hold non-finite values")
    bad = [d for d in mirror_dims if not 0 <= int(d) < actions.shape[1]]
    if bad:
        raise ValueError(f"mirror_dims {bad} out of range for {actions.shape[1]}-D actions")
    fitted = actions.astype(np.float64)
    if mirror_dims:
        mirrored = fitted.copy()
        mirrored[:, list(mirror_dims)] *= -1.0
        fitted = np.concatenate([fitted, mirrored])
    km = KMeans(n_clusters=k, n_init=n_init, random_state=seed).fit(fitted)
    # the inertia of the actions themselves, so that it compares with bins fitted without a mirror
    inertia = float(-km.score(actions.astype(np.float64))) if mirror_dims else float(km.inertia_)
    return ActionBins(km.cluster_centers_.astype(np.float32), inertia, len(actions), seed)


def plot_action_bins(actions: np.ndarray, bins: ActionBins, max_points: int = 20000, seed: int = 0):
    """Actions coloured by their bin, centres marked (2-D actions; first two dims otherwise)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(seed)
    if len(actions) > max_points:
        actions = actions[rng.choice(len(actions), max_points, replace=False)]
    labels = bins.assign(actions)
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.scatter(actions[:, 0], actions[:, 1], c=labels, cmap="tab20", s=3, alpha=0.5)
    ax.scatter(bins.centers[:, 0], bins.centers[:, 1], c="k", marker="x", s=60, label="bin centres")
    ax.set_xlabel("action[0]")
    ax.set_ylabel("action[1]")
    ax.set_title(f"{bins.k} k-means action bins over {bins.n_actions} training actions")
    ax.legend(loc="upper right")
    ax.set_aspect("equal")
    fig.tight_layout()
    return fig
