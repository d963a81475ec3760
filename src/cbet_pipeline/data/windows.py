"""Training windows with goals from the same episode's strict future, sampled in batches.

A sample is T consecutive observations with their actions, steps t .. t+T-1, and a goal
window of G observations starting at t' > t + T (the issue's and the authors' rule), so the
goal lies strictly in the window's future and inside the same episode. Everything is index arithmetic on
whole arrays: one batch costs a handful of tensor gathers and no per-sample Python.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import hashlib
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import pyarrow as pa
import torch

from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.tables import column_to_numpy

# How a training window's goal is drawn from its episode: "episode_end", its last frames;
# "random_future", uniformly after the window (hindsight relabelling); "random_episode",
# uniformly anywhere in the episode, before the window too: for goals that say which way to go
# (the fork road's route frames) rather than where to stop, which a rollout passes and keeps;
# "end_or_future", half of the windows (drawn per batch) the episode's end, the others a random
# future: goals that are whole outcomes (a sequence's last frames, as the kitchen's evaluation
# gives them) beside hindsight goals on the way to one.
GoalRule = Literal["random_future", "episode_end", "random_episode", "end_or_future"]
GOAL_RULES = ("random_future", "episode_end", "random_episode", "end_or_future")
END_OR_FUTURE_END_FRACTION = 0.5


@dataclass
class Normalizer:
    """Per-dimension mean and std fitted on the training split; saved with the model."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(
        cls, x: np.ndarray | RowSource, min_std: float = 1e-4, rows: np.ndarray | None = None
    ) -> Normalizer:
        """Mean and std over `rows` of `x` (all rows by default), in float64, read in chunks of
        rows, so that observations that do not fit in memory give the same numbers as those that do."""
        rows = np.arange(len(x)) if rows is None else np.asarray(rows, np.int64)
        if len(rows) == 0:
            raise ValueError("cannot fit a normaliser on no rows")
        chunks = row_chunks(rows)
        total = sum(take_rows(x, c).sum(axis=0, dtype=np.float64) for c in chunks)
        mean = total / len(rows)
        # two passes: no cancellation
        square = sum(np.square(take_rows(x, c) - mean).sum(axis=0) for c in chunks)
        std = np.sqrt(square / len(rows))
        return cls(mean.astype(np.float32), np.maximum(std, min_std).astype(np.float32))

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> Normalizer:
        return cls(np.asarray(d["mean"], np.float32), np.asarray(d["std"], np.float32))


NORMALIZER_CHUNK_ROWS = 16384


class RowSource(Protocol):
    """Observations [rows, D] read a few rows at a time: what the sampler needs of data that
    need not fit in memory (memory-mapped feature columns, composed per batch)."""

    @property
    def shape(self) -> tuple[int, int]: ...

    def __len__(self) -> int: ...

    def take(self, rows: np.ndarray) -> np.ndarray:
        """float32 [len(rows), D]."""
        ...


@dataclass(frozen=True)
class ConcatenatedRows:
    """Column blocks [rows, d_i] side by side, block i tiled `repeats[i]` times, assembled only
    for the rows asked for: the visual observation (each camera's embedding, proprio tiled)
    without its [rows, D] matrix, which at 10x the default play data is 4.5 GB.

    The blocks may be views of a memory-mapped file; `take` reads just those rows' pages."""

    blocks: tuple[np.ndarray, ...]
    repeats: tuple[int, ...]

    def __post_init__(self) -> None:
        if len(self.blocks) != len(self.repeats) or not self.blocks:
            raise ValueError(f"{len(self.blocks)} blocks with {len(self.repeats)} repeats")
        rows = {b.shape[0] for b in self.blocks}
        if len(rows) != 1 or any(b.ndim != 2 for b in self.blocks):
            raise ValueError(
                f"blocks must be [rows, d] with one row count, got {[b.shape for b in self.blocks]}"
            )

    @property
    def shape(self) -> tuple[int, int]:
        return len(self), sum(b.shape[1] * r for b, r in zip(self.blocks, self.repeats))

    def __len__(self) -> int:
        return self.blocks[0].shape[0]

    def take(self, rows: np.ndarray) -> np.ndarray:
        return self._assemble([gather_rows(b, rows) for b in self.blocks])

    def matrix(self) -> np.ndarray:
        """Every row, [rows, D] in memory (the blocks read whole, not gathered row by row)."""
        return self._assemble(list(self.blocks))

    def digest(self, chunk_rows: int = NORMALIZER_CHUNK_ROWS) -> str:
        """SHA-256 of the observations these rows make (each block's values and its repeat
        count), read a chunk of rows at a time: what a comparison's methods all learnt from."""
        h = hashlib.sha256(
            repr([(b.shape[1], str(b.dtype), r) for b, r in zip(self.blocks, self.repeats)]).encode()
        )
        for block in self.blocks:
            for i in range(0, len(block), chunk_rows):
                h.update(np.ascontiguousarray(block[i : i + chunk_rows]).tobytes())
        return h.hexdigest()

    def _assemble(self, taken: list[np.ndarray]) -> np.ndarray:
        parts = [np.tile(t, (1, r)) if r != 1 else t for t, r in zip(taken, self.repeats) if r]
        return np.concatenate(parts, axis=1).astype(np.float32, copy=False)


def row_chunks(rows: np.ndarray, size: int = NORMALIZER_CHUNK_ROWS) -> list[np.ndarray]:
    """`rows` in consecutive pieces of at most `size`: how data that need not fit in memory are read through."""
    return [rows[i : i + size] for i in range(0, len(rows), size)]


GATHER_THREADS = 8  # concurrent page faults: 7x faster than one reader on this machine's disk
_GATHER_POOL = concurrent.futures.ThreadPoolExecutor(GATHER_THREADS, thread_name_prefix="gather")


def gather_rows(array: np.ndarray, rows: np.ndarray, min_rows_per_thread: int = 64) -> np.ndarray:
    """array[rows], read in ascending row order by several threads at once: for a memory-mapped
    array larger than the page cache, a batch's rows are page faults on disk, which sorted
    and concurrent come back several times faster (NumPy's copy releases the GIL). The
    result is array[rows] exactly."""
    rows = np.asarray(rows, np.int64)
    if len(rows) < 2 * min_rows_per_thread:
        return np.asarray(array[rows])
    unique, inverse = np.unique(rows, return_inverse=True)
    threads = min(GATHER_THREADS, len(unique) // min_rows_per_thread)
    if threads < 2:
        return np.asarray(array[unique])[inverse]
    parts = np.array_split(unique, threads)
    taken = np.concatenate(list(_GATHER_POOL.map(lambda part: np.asarray(array[part]), parts)))
    return taken[inverse]


def take_rows(x: np.ndarray | RowSource, rows: np.ndarray) -> np.ndarray:
    """float32 rows of an array or of a `RowSource`."""
    return np.asarray(x[rows], np.float32) if isinstance(x, np.ndarray) else x.take(rows)


def keep_mask(dim: int, keep: list[int] | None) -> np.ndarray:
    """A 0/1 float mask over `dim` dimensions; `None` keeps all."""
    mask = np.ones(dim, dtype=np.float32)
    if keep is not None:
        mask[:] = 0.0
        mask[np.asarray(keep, dtype=np.int64)] = 1.0
    return mask


Array = np.ndarray | torch.Tensor


@dataclass(frozen=True)
class ObservationProcessor:
    """What every observation goes through before the network, in training and acting alike:
    normalised with the training split's statistics, then the dimensions the policy must not
    see zeroed, with one mask for observations and one for goals (block push: the targets'
    poses hidden; goals keep the blocks' xy). The sampler, the policy and the network's input
    noise all read it; the policy folder saves its parts (the normaliser, the model's keep lists)."""

    normalizer: Normalizer
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None

    @property
    def dim(self) -> int:
        return len(self.normalizer.mean)

    @functools.cached_property
    def _numpy(self) -> tuple[np.ndarray, ...]:
        """mean, std, observation mask, goal mask: built once (the policy reads them every step)."""
        return (self.normalizer.mean, self.normalizer.std, keep_mask(self.dim, self.obs_keep),
                keep_mask(self.dim, self.goal_keep))  # fmt: skip

    @functools.cached_property
    def _torch(self) -> tuple[torch.Tensor, ...]:
        return tuple(torch.as_tensor(a) for a in self._numpy)

    def _parts(self, x: Array) -> tuple:
        return self._torch if isinstance(x, torch.Tensor) else self._numpy

    def normalise(self, x: Array) -> Array:
        """(x - mean) / std, in NumPy or torch (the same float32 operations, the same bits)."""
        mean, std, _, _ = self._parts(x)
        return (x - mean) / std

    def observations(self, x: Array, normalised: bool = False) -> Array:
        """Observations [..., D] as the network reads them."""
        return (x if normalised else self.normalise(x)) * self._parts(x)[2]

    def goals(self, x: Array, normalised: bool = False) -> Array:
        """Goal frames [..., D] as the network reads them."""
        return (x if normalised else self.normalise(x)) * self._parts(x)[3]


def nearest_bin(actions: torch.Tensor, bin_centers: torch.Tensor) -> torch.Tensor:
    """Index of the nearest centre for every action ([..., A] -> [...]): BeT's bin of an action."""
    flat = actions.reshape(-1, actions.shape[-1])
    return torch.cdist(flat, bin_centers).argmin(dim=-1).reshape(actions.shape[:-1])


@dataclass
class Batch:
    obs: torch.Tensor  # [B, T, D] normalised and masked
    actions: torch.Tensor  # [B, T, A]
    action_bins: torch.Tensor  # [B, T]
    goal: torch.Tensor  # [B, G, D] normalised and masked
    labels: torch.Tensor | None  # [B, L]
    start: torch.Tensor  # [B] global row of the window's first step
    goal_start: torch.Tensor  # [B] global row of the goal's first step
    # Structured observations: per-camera feature maps beside `obs` (then the proprio part).
    obs_maps: dict[str, torch.Tensor] | None = None  # {camera: [B, T, C, H, W]}
    goal_maps: dict[str, torch.Tensor] | None = None  # {camera: [B, G, C, H, W]}
    # The window's episode's first observation, for objectives that pair a goal with where its
    # episode began (GoFAR's dual); gathered only by a sampler built with `first_frame`.
    first_obs: torch.Tensor | None = None  # [B, 1, D] normalised and masked
    # The frame `future_offset` steps after the window's last step (its episode's last frame
    # where that runs past the end), as a goal (GTI's goal network); with `future_offset` only.
    future_goal: torch.Tensor | None = None  # [B, 1, D] normalised and goal-masked
    # Which frames lie inside the window's episode (the rest repeat its last frame and action);
    # only from a sampler built with `pad_end`, for objectives that weigh each step's action.
    inside: torch.Tensor | None = None  # [B, T] bool

    def to(self, device: torch.device) -> Batch:
        """The batch on `device` (the sampler keeps its windows in host memory)."""

        def move(value):
            if isinstance(value, dict):
                return {k: v.to(device, non_blocking=True) for k, v in value.items()}
            return None if value is None else value.to(device, non_blocking=True)

        return Batch(**{f.name: move(getattr(self, f.name)) for f in dataclasses.fields(self)})


class WindowSampler:
    """All windows of one split, held as tensors; `batch(idx)` gathers them vectorised."""

    def __init__(
        self,
        states: np.ndarray,
        actions: np.ndarray,
        first_row: np.ndarray,
        length: np.ndarray,
        window: int,
        goal_length: int,
        processor: ObservationProcessor,
        bin_centers: np.ndarray,
        goal_rule: GoalRule = "random_future",
        labels: np.ndarray | None = None,
        maps: dict[str, np.ndarray] | None = None,
        rows: np.ndarray | None = None,
        first_frame: bool = False,
        future_offset: int = 0,
        pad_end: bool = False,
    ):
        """`states` [rows, D] in memory are normalised once, here; a `RowSource` (observations
        that need not fit in memory) is read and normalised per batch: the same float32
        operations on the same numbers, so the same batches. `rows` [split rows] names the
        row of `states` (and of `maps`) behind each of the split's rows, for a source the
        split is not copied out of; by default the split's rows are `states`' own.

        `maps` {camera: [rows, C, H, W]} (any float dtype, kept as it is: float16 halves the
        memory; a memory-mapped array stays on disk) are gathered beside the states. With
        `first_frame` every batch carries its windows' episodes' first observations; with
        `future_offset` > 0, the goal frame that many steps after each window's last step. With
        `pad_end` a window may start at any step but the last and run past its episode's end,
        the frames (and goals) beyond it the episode's last: every step is some window's first
        (relay imitation's relabelling reaches the end of play this way)."""
        if goal_rule not in GOAL_RULES:
            raise ValueError(f"unknown goal rule {goal_rule!r}; known: {GOAL_RULES}")
        self.window, self.goal_length, self.goal_rule = window, goal_length, goal_rule
        self.first_frame = first_frame
        if future_offset < 0:
            raise ValueError(f"future_offset counts steps ahead: >= 0, got {future_offset}")
        self.future_offset = int(future_offset)
        self.processor, self.source, self.obs, self.goal_obs = processor, None, None, None
        self.row_map = None if rows is None else torch.from_numpy(np.asarray(rows, np.int64))
        if isinstance(states, np.ndarray) and rows is None:
            norm = processor.normalise(states)
            self.obs = torch.from_numpy(
                np.ascontiguousarray(processor.observations(norm, normalised=True), np.float32)
            )
            self.goal_obs = torch.from_numpy(
                np.ascontiguousarray(processor.goals(norm, normalised=True), np.float32)
            )
        else:
            self.source = states
        self.actions = torch.from_numpy(np.ascontiguousarray(actions, np.float32))
        if self.row_map is not None and len(self.row_map) != len(self.actions):
            raise ValueError(f"rows names {len(self.row_map)} rows, the actions have {len(self.actions)}")
        centers = torch.from_numpy(np.asarray(bin_centers, np.float32))
        self.action_bins = nearest_bin(self.actions, centers)
        self.labels = None if labels is None else torch.from_numpy(np.asarray(labels, np.float32))
        self.maps = None
        if maps is not None:
            wrong = {c: m.shape for c, m in maps.items() if len(m) != len(states) or m.ndim != 4}
            if wrong:
                raise ValueError(
                    f"feature maps must be [{len(states)}, C, H, W] like the states; got {wrong}"
                )
            self.maps = {c: m if isinstance(m, np.memmap) else torch.from_numpy(np.ascontiguousarray(m))
                         for c, m in maps.items()}  # fmt: skip

        # A window may start at t (episode-relative) when a goal fits strictly after it:
        # t + T + 1 <= L - G  <=>  t <= L - G - T - 1; with pad_end at any t <= L - 2.
        first_row = np.asarray(first_row, np.int64)
        length = np.asarray(length, np.int64)
        self.pad_end = bool(pad_end)
        n_starts = np.maximum(length - 1 if pad_end else length - goal_length - window, 0)
        episode = np.repeat(np.arange(len(length)), n_starts)
        offset = np.arange(n_starts.sum()) - np.repeat(np.cumsum(n_starts) - n_starts, n_starts)
        self.start = torch.from_numpy(first_row[episode] + offset)
        self.episode = torch.from_numpy(episode)
        self.last_goal_start = torch.from_numpy(first_row[episode] + length[episode] - goal_length)
        # "random_episode": from the episode's start
        self.first_goal_start = torch.from_numpy(first_row[episode])
        self.last_row = torch.from_numpy(first_row[episode] + length[episode] - 1)
        self._t_range = torch.arange(window)
        self._g_range = torch.arange(goal_length)

    def __len__(self) -> int:
        return len(self.start)

    @property
    def obs_dim(self) -> int:
        return self.processor.dim

    def batch(self, idx: torch.Tensor, generator: torch.Generator | None = None) -> Batch:
        start = self.start[idx]
        rows = start[:, None] + self._t_range
        earliest = (
            self.first_goal_start[idx] if self.goal_rule == "random_episode" else start + self.window + 1
        )
        latest = self.last_goal_start[idx]
        inside = None
        if self.pad_end:
            inside = rows <= self.last_row[idx][:, None]
            rows = torch.minimum(rows, self.last_row[idx][:, None])
            earliest = torch.minimum(earliest, latest)
        if self.goal_rule == "episode_end":
            goal_start = latest
        else:
            span = (latest - earliest + 1).to(torch.float32)
            u = torch.rand(len(idx), generator=generator)
            goal_start = earliest + (u * span).long().clamp_max(span.long() - 1)
            if self.goal_rule == "end_or_future":
                at_end = torch.rand(len(idx), generator=generator) < END_OR_FUTURE_END_FRACTION
                goal_start = torch.where(at_end, latest, goal_start)
        goal_rows = goal_start[:, None] + self._g_range
        labels = None if self.labels is None else self.labels[self.episode[idx]]
        obs_maps = goal_maps = None
        if self.maps is not None:
            obs_maps = {c: self._gather(m, rows) for c, m in self.maps.items()}
            goal_maps = {c: self._gather(m, goal_rows) for c, m in self.maps.items()}
        first_rows = self.first_goal_start[idx][:, None] if self.first_frame else None
        future_rows = None
        if self.future_offset:
            ahead = start + self.window - 1 + self.future_offset
            future_rows = torch.minimum(ahead, self.last_row[idx])[:, None]
        first_obs = future_goal = None
        if self.source is None:
            obs, goal = self.obs[rows], self.goal_obs[goal_rows]
            if first_rows is not None:
                first_obs = self.obs[first_rows]
            if future_rows is not None:
                future_goal = self.goal_obs[future_rows]
        else:
            obs = self.processor.observations(torch.from_numpy(self._read(rows)))
            goal = self.processor.goals(torch.from_numpy(self._read(goal_rows)))
            if first_rows is not None:
                first_obs = self.processor.observations(torch.from_numpy(self._read(first_rows)))
            if future_rows is not None:
                future_goal = self.processor.goals(torch.from_numpy(self._read(future_rows)))
        return Batch(
            obs=obs,
            actions=self.actions[rows],
            action_bins=self.action_bins[rows],
            goal=goal,
            labels=labels,
            start=start,
            goal_start=goal_start,
            obs_maps=obs_maps,
            goal_maps=goal_maps,
            first_obs=first_obs,
            future_goal=future_goal,
            inside=inside,
        )

    def _source_rows(self, rows: torch.Tensor) -> np.ndarray:
        return (rows if self.row_map is None else self.row_map[rows]).reshape(-1).numpy()

    def _read(self, rows: torch.Tensor) -> np.ndarray:
        """float32 [*rows.shape, D] observations of the source, before normalisation."""
        return take_rows(self.source, self._source_rows(rows)).reshape(*rows.shape, -1)

    def _gather(self, maps: torch.Tensor | np.ndarray, rows: torch.Tensor) -> torch.Tensor:
        if isinstance(maps, torch.Tensor) and self.row_map is None:
            return maps[rows]
        taken = gather_rows(maps, self._source_rows(rows))  # a memory-mapped array: these rows' pages only
        return torch.from_numpy(taken).reshape(*rows.shape, *taken.shape[1:])

    def epoch(self, batch_size: int, generator: torch.Generator | None = None, shuffle: bool = True):
        """Every window once, in random order, in batches (the last one may be smaller)."""
        order = torch.randperm(len(self), generator=generator) if shuffle else torch.arange(len(self))
        for i in range(0, len(order), batch_size):
            yield self.batch(order[i : i + batch_size], generator)


def split_arrays(
    steps: pa.Table,
    episodes: pa.Table,
    split: str,
    observations: np.ndarray | RowSource | None = None,
    maps: dict[str, np.ndarray] | None = None,
) -> dict:
    """States, actions and episode offsets of one split, re-indexed to be contiguous.

    `observations` [rows, D] replaces the state column (e.g. encoded camera frames);
    `maps` {camera: [rows, C, H, W]} are split the same way (under "maps"). Observations
    that are a `RowSource` and memory-mapped maps are not copied: "states" and "maps" stay
    whole and "rows" names the split's rows in them (None where the split was copied out)."""
    states = column_to_numpy(steps, "state") if observations is None else observations
    if len(states) != steps.num_rows:
        raise ValueError(f"observations have {len(states)} rows, the steps table {steps.num_rows}")
    if maps is not None and (wrong := {c: len(m) for c, m in maps.items() if len(m) != steps.num_rows}):
        raise ValueError(f"feature maps have {wrong} rows, the steps table {steps.num_rows}")
    actions = column_to_numpy(steps, "action")
    view = Episodes.of(episodes)
    mask = view.in_split(split)
    length = view.length[mask]
    rows = view.rows(mask)
    new_first = np.concatenate([[0], np.cumsum(length)[:-1]]) if len(length) else np.array([], np.int64)
    in_place = not isinstance(states, np.ndarray) or any(
        isinstance(m, np.memmap) for m in (maps or {}).values()
    )
    return {
        "states": states if in_place else states[rows],
        "rows": rows if in_place else None,
        "actions": actions[rows],
        "first_row": new_first.astype(np.int64),
        "length": length.astype(np.int64),
        "episode_index": view.index[mask],
        "mode": view.mode[mask],
        "maps": None if maps is None else maps if in_place else {c: m[rows] for c, m in maps.items()},
    }
