"""The episodes table as the arrays every stage asks of it: which steps-table rows an episode
holds, its last rows, its split and its play mode.

Splits have one vocabulary, `SPLITS` ("train", "validation"); the evaluation's "heldout"
goal set is drawn from the validation split, and that mapping is written once, in
`cbet_pipeline.evaluation.run.GOAL_SET_SPLITS`.

    episodes = Episodes.of(tables.episodes)
    rows = episodes.rows(episodes.in_split("train"))       # steps-table rows of the training split
    goal_rows = episodes.last_rows(chosen, goal_length)    # [len(chosen), G]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from cbet_pipeline.data.tables import TRAIN, VALIDATION, column_to_numpy, mode_labels

SPLITS = (TRAIN, VALIDATION)


@dataclass(frozen=True)
class Episodes:
    """Per-episode arrays, in table order; positions (0..n-1) index them, `index` is the
    `episode_index` column the steps table refers to."""

    index: np.ndarray  # [n] int64 episode_index
    name: tuple[str, ...]
    first_row: np.ndarray  # [n] int64, into the steps table
    length: np.ndarray  # [n] int64
    split: np.ndarray  # [n] str
    mode: np.ndarray  # [n] int64, -1 where the play metadata has none
    label: np.ndarray | None = None  # [n, L] float32: the recorder's label vectors, where it wrote them

    @classmethod
    def of(cls, episodes: pa.Table) -> Episodes:
        columns = episodes.column_names
        mode = episodes.column("mode").to_numpy() if "mode" in columns else None
        index = episodes.column("episode_index").to_numpy().astype(np.int64)
        n = episodes.num_rows
        return cls(
            index=index,
            name=tuple(
                episodes.column("episode_name").to_pylist() if "episode_name" in columns else map(str, index)
            ),
            first_row=episodes.column("first_row").to_numpy().astype(np.int64),
            length=episodes.column("length").to_numpy().astype(np.int64),
            split=np.asarray(episodes.column("split").to_pylist()),
            mode=np.full(n, -1, np.int64) if mode is None else mode.astype(np.int64),
            label=column_to_numpy(episodes, "label").astype(np.float32) if "label" in columns else None,
        )

    def labels(self, label_dim: int, which: np.ndarray | None = None) -> np.ndarray:
        """[len(which), label_dim] what a label-conditioned policy reads for each chosen episode
        (a bool mask or positions): the recorder's label vectors where the table has them
        (kitchen: completed tasks, multi-hot), else the play mode one-hot."""
        chosen = np.arange(len(self)) if which is None else np.asarray(which)
        if chosen.dtype == bool:
            chosen = np.flatnonzero(chosen)
        if self.label is None:
            return mode_labels(self.mode[chosen], label_dim)
        if self.label.shape[1] != label_dim:
            raise ValueError(
                f"the episodes' labels have {self.label.shape[1]} dims, the policy takes {label_dim}"
            )
        return self.label[chosen]

    def __len__(self) -> int:
        return len(self.index)

    def in_split(self, split: str) -> np.ndarray:
        """[n] bool: the episodes of `split` ("train" or "validation")."""
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        return self.split == split

    def rows(self, which: np.ndarray | None = None) -> np.ndarray:
        """The steps-table rows of the chosen episodes (a bool mask or positions), in order."""
        chosen = np.arange(len(self)) if which is None else np.asarray(which)
        if chosen.dtype == bool:
            chosen = np.flatnonzero(chosen)
        if len(chosen) == 0:
            return np.array([], np.int64)
        return np.concatenate(
            [np.arange(f, f + n) for f, n in zip(self.first_row[chosen], self.length[chosen])]
        )

    def row_mask(self, split: str, num_rows: int) -> np.ndarray:
        """[num_rows] bool: the steps-table rows of episodes in `split`."""
        mask = np.zeros(num_rows, dtype=bool)
        mask[self.rows(self.in_split(split))] = True
        return mask

    def last_rows(self, positions: np.ndarray, count: int) -> np.ndarray:
        """[len(positions), count]: the rows of each chosen episode's last `count` steps."""
        positions = np.asarray(positions, np.int64)
        end = self.first_row[positions] + self.length[positions]
        return end[:, None] - count + np.arange(count)[None, :]

    def positions_of(self, episode_index: np.ndarray) -> np.ndarray:
        """Positions of the episodes with these `episode_index` values."""
        where = {int(e): p for p, e in enumerate(self.index.tolist())}
        try:
            return np.array([where[int(e)] for e in np.asarray(episode_index).tolist()], np.int64)
        except KeyError as err:
            raise KeyError(f"episode_index {err.args[0]} is not in the episodes table") from None
