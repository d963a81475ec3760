"""BeT's relay-kitchen arrays: the folder the authors' code reads.

    observations_seq.npy   [N, T, D] or [T, N, D] float (kitchen: 60-D, the state 30 + a goal 30)
    actions_seq.npy        the same two axes, [.., A]
    existence_mask.npy     the same two axes: 1 where a step exists, then 0 (padding)
    onehot_goals.pth       optional: the tasks each episode did, [N, K] or per step [N, T, K]
                           (a plain tensor, loaded with weights_only=True: never a pickle)

Code in the wild disagrees on which of the two axes is time, so the reader finds it from the
mask: along time every episode's mask reads 1...1 0...0.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.foreign.base import ImportedEpisodes, imported_episode, inside_source
from cbet_pipeline.recording import DatasetFileError

FORMAT = "bet"
OBSERVATIONS, ACTIONS, MASK, GOALS = (
    "observations_seq.npy",
    "actions_seq.npy",
    "existence_mask.npy",
    "onehot_goals.pth",
)


@dataclass(frozen=True)
class BetArraysConfig:
    env_id: str = "FrankaKitchen-v1"
    fps: float = 12.5  # the relay-kitchen env steps 0.08 s
    time_axis: int | None = None  # None: found from the mask; 0 or 1 to say it when the mask cannot


def _load_array(folder: Path, name: str) -> np.ndarray:
    path = inside_source(folder, name)
    if not path.is_file():
        raise DatasetFileError(
            path, f"missing: a BeT relay-kitchen folder holds {OBSERVATIONS}, {ACTIONS} and {MASK}"
        )
    _check_npy_size(path)
    try:
        return np.load(path, allow_pickle=False)
    except ValueError as err:  # object arrays need pickles, which are refused
        raise DatasetFileError(path, f"not a plain numeric .npy array ({err})") from err
    except (OSError, EOFError) as err:
        raise DatasetFileError(path, f"unreadable .npy file ({err})") from err


def _check_npy_size(path: Path) -> None:
    """Refuse a .npy whose header declares more data than the file holds, before np.load
    allocates it (a 100-byte file can claim 10^13 elements and exhaust memory)."""
    try:
        with path.open("rb") as f:
            version = np.lib.format.read_magic(f)
            read_header = (
                np.lib.format.read_array_header_1_0
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )
            shape, _, dtype = read_header(f)
            offset = f.tell()
    except (ValueError, OSError, EOFError) as err:
        raise DatasetFileError(path, f"not a .npy file ({err})") from err
    if dtype.hasobject:
        raise DatasetFileError(
            path,
            f"not a plain numeric .npy array: dtype {dtype} holds Python objects (pickles), which are refused",
        )
    declared = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
    held = path.stat().st_size - offset
    if declared != held:
        raise DatasetFileError(path, f"the header declares shape {tuple(shape)} of {dtype} ({declared:,} bytes); the "
                                     f"file holds {held:,}")  # fmt: skip


def _runs_of_ones(mask: np.ndarray) -> bool:
    """Every row reads 1...1 0...0 with at least one 1."""
    return bool((mask[:, 0] == 1).all() and (np.diff(mask, axis=1) <= 0).all())


def _mean_step(observations: np.ndarray, mask: np.ndarray, axis: int) -> float:
    """Mean absolute change between neighbours along `axis`, where both exist."""
    both = np.logical_and(
        np.take(mask, range(1, mask.shape[axis]), axis), np.take(mask, range(mask.shape[axis] - 1), axis)
    )
    change = np.abs(np.diff(observations.astype(np.float64), axis=axis)).mean(axis=-1)
    return float(np.nanmean(change[both.astype(bool)])) if both.any() else float("nan")


def find_time_axis(mask: np.ndarray, where: Path, time_axis: int | None = None,
                   observations: np.ndarray | None = None) -> int:  # fmt: skip
    """The axis of `mask` [a, b] along which each episode's steps run (0 or 1).

    When the mask reads 1...1 0...0 both ways (episodes stored longest first, or no padding),
    the observations decide: they change far less from one step to the next than from one
    episode to the next."""
    if mask.ndim != 2:
        raise DatasetFileError(
            where, f"the mask must be 2-D [episodes, time] or [time, episodes], got shape {mask.shape}"
        )
    if not np.isin(mask, (0, 1)).all():
        raise DatasetFileError(
            where, f"the mask must hold only 0 and 1, got values {np.unique(mask)[:5].tolist()}"
        )
    fits = [axis for axis in (0, 1) if _runs_of_ones(mask.T if axis == 0 else mask)]
    if time_axis is not None:
        if time_axis not in fits:
            raise DatasetFileError(where, f"time_axis={time_axis} given, but the mask does not read 1...1 0...0 "
                                        f"along axis {time_axis}")  # fmt: skip
        return time_axis
    if not fits:
        raise DatasetFileError(where, f"the mask of shape {mask.shape} reads 1...1 0...0 along neither axis")
    if len(fits) == 1:
        return fits[0]
    if observations is not None:
        steps = [_mean_step(observations, mask, axis) for axis in (0, 1)]
        if np.isfinite(steps).all() and max(steps) > 2 * min(steps):
            return int(np.argmin(steps))
    raise DatasetFileError(where, f"the mask of shape {mask.shape} reads 1...1 0...0 along both axes and the "
                                f"observations do not tell which is time; set time_axis (0 or 1)")  # fmt: skip


def _episodes_first(values: np.ndarray, time_axis: int) -> np.ndarray:
    return values if time_axis == 1 else np.swapaxes(values, 0, 1)


def _load_goals(path: Path, mask: np.ndarray, time_axis: int) -> np.ndarray:
    """[N, K] per-episode goal vectors (a per-step array [.., .., K] is reduced over the episode)."""
    try:
        goals = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - weights_only refuses pickles with a bare UnpicklingError
        # torch's advice on unpickling untrusted files follows; it is not ours to give
        reason = str(err).split(".")[0]
        raise DatasetFileError(path, f"not a plain tensor file loadable without pickles ({type(err).__name__}: {reason})") \
            from err  # fmt: skip
    if not isinstance(goals, torch.Tensor):
        raise DatasetFileError(path, f"must hold one tensor, got {type(goals).__name__}")
    goals = goals.detach().numpy().astype(np.float32)
    n = mask.shape[1 - time_axis]
    if goals.ndim == 2 and goals.shape[0] == n:
        per_episode = goals
    elif goals.ndim == 3 and goals.shape[:2] == mask.shape:
        steps = _episodes_first(goals, time_axis)
        valid = _episodes_first(mask, time_axis).astype(bool)
        per_episode = np.where(valid[..., None], steps, 0.0).max(axis=1)
    else:
        raise DatasetFileError(
            path, f"shape {goals.shape} fits neither [{n}, K] nor the mask's {mask.shape} + [K]"
        )
    if not np.isfinite(per_episode).all():
        raise DatasetFileError(path, "has non-finite values")
    return per_episode


def read_bet_arrays(folder: str | Path, config: BetArraysConfig = BetArraysConfig()) -> ImportedEpisodes:
    """Every episode of a BeT relay-kitchen folder, validated; raises RecordingError naming the file."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetFileError(folder, "no such folder (a BeT relay-kitchen folder of .npy arrays)")
    observations = _load_array(folder, OBSERVATIONS)
    actions = _load_array(folder, ACTIONS)
    mask = _load_array(folder, MASK)
    if mask.ndim == 3 and mask.shape[-1] == 1:
        mask = mask[..., 0]
    if mask.dtype == np.bool_:  # a boolean mask is valid; its differences must be signed
        mask = mask.astype(np.int8)
    if mask.size == 0:
        raise DatasetFileError(folder / MASK, f"shape {mask.shape}: no episodes or no steps")
    for name, values in ((OBSERVATIONS, observations), (ACTIONS, actions)):
        if values.ndim != 3 or values.shape[:2] != mask.shape:
            raise DatasetFileError(
                folder / name, f"shape {values.shape} does not match the mask's {mask.shape} + [D]"
            )
        if not (np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer)):
            raise DatasetFileError(
                folder / name, f"dtype {values.dtype} is not real numbers (integers or floats)"
            )
        if values.shape[2] == 0:
            raise DatasetFileError(folder / name, f"shape {values.shape}: no dimensions per step")
    time_axis = find_time_axis(mask, folder / MASK, config.time_axis, observations)
    goals = _load_goals(inside_source(folder, GOALS), mask, time_axis) if (folder / GOALS).exists() else None
    observations, actions = _episodes_first(observations, time_axis), _episodes_first(actions, time_axis)
    lengths = _episodes_first(mask, time_axis).sum(axis=1).astype(int)
    episodes = []
    for i, length in enumerate(lengths):
        extra = {"bet_index": i, **({"label": goals[i].tolist()} if goals is not None else {})}
        episodes.append(imported_episode(folder / f"episode_{i:06d}", observations[i, :length], actions[i, :length],
                                         env_id=config.env_id, fps=config.fps, source=f"{FORMAT}:{folder.name}",
                                         extra=extra, what=f"{OBSERVATIONS}/{ACTIONS} episode {i}"))  # fmt: skip
    return ImportedEpisodes(folder, FORMAT, episodes)
