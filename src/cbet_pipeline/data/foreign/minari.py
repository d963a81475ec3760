"""Farama Minari datasets (`$MINARI_DATASETS_PATH/<namespace>/<name>-vN/data/`), read and
written with the `minari` package itself, HDF5 or Arrow back end.

Minari stores T + 1 observations for T actions. Read: every observation is a state of ours
(the final one is the episode's last state), and the final state, which has no action in
Minari, gets a zero action. Written: our T states are the T observations, our first T - 1
actions Minari's actions, and our own actions, all T, ride along in `infos["action"]`, so
ours -> Minari -> ours is exact. Rewards are written as 0 (play has none), the last step is a
truncation. Camera frames are not exported. Each episode's seed is Minari's episode seed; our metadata (splits, tasks, labels)
rides in the episode's metadata as `cbet_metadata` (JSON), which other readers ignore.
"""

from __future__ import annotations

import json
import os
import shutil
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pyarrow as pa
from minari.data_collector import EpisodeBuffer

from cbet_pipeline.data.foreign.base import (
    ImportedEpisodes,
    exported_metadata,
    files_inside_source,
    imported_episode,
    is_positive_number,
    saved_metadata,
)
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.files import new_stage, publish_directory
from cbet_pipeline.recording import DatasetFileError, RecordingError

FORMAT = "minari"
OBSERVATION_KEY = "observation"  # the state inside a Dict observation (gymnasium-robotics' convention)
OUR_ACTIONS = "action"  # infos key of an export: our actions, one per observation
OUR_METADATA = "cbet_metadata"


@dataclass(frozen=True)
class MinariConfig:
    dataset_id: str = ""  # e.g. "D4RL/kitchen/mixed-v2"
    datasets_path: str | None = None  # None: $MINARI_DATASETS_PATH, else ~/.minari/datasets
    fps: float = 12.5  # Minari does not store a rate
    env_id: str | None = None  # None: the dataset's env_spec id

    def __post_init__(self) -> None:
        if not is_positive_number(self.fps):
            raise ValueError(f"MinariConfig.fps must be a positive number, got {self.fps!r}")


def datasets_root(datasets_path: str | Path | None) -> Path:
    """Absolute: minari joins a relative root onto paths it has already joined."""
    if datasets_path is not None:
        return Path(datasets_path).absolute()
    return Path(os.environ.get("MINARI_DATASETS_PATH", Path.home() / ".minari" / "datasets")).absolute()


def dataset_folder(config: MinariConfig) -> Path:
    """The dataset's folder (what DVC tracks): <root>/<dataset_id>."""
    return datasets_root(config.datasets_path) / config.dataset_id


def _flat(observations: object, path: Path, what: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The state array of an episode's observations, and any other parts of a Dict observation
    flattened to "key/sub" names (kitchen: achieved_goal/<task>, desired_goal/<task>)."""
    if isinstance(observations, np.ndarray):
        return observations, {}
    if not isinstance(observations, dict) or OBSERVATION_KEY not in observations:
        raise RecordingError(
            path,
            f"{what}: observations must be an array or a Dict with {OBSERVATION_KEY!r}, got "
            f"{sorted(observations) if isinstance(observations, dict) else type(observations)}",
        )
    parts: dict[str, np.ndarray] = {}

    def walk(prefix: str, value: object) -> None:
        if isinstance(value, dict):
            for key, sub in value.items():
                walk(f"{prefix}/{key}" if prefix else str(key), sub)
        else:
            parts[prefix] = np.asarray(value)

    walk("", {k: v for k, v in observations.items() if k != OBSERVATION_KEY})
    return np.asarray(observations[OBSERVATION_KEY]), parts


def read_minari(config: MinariConfig) -> ImportedEpisodes:
    """Every episode of a local Minari dataset, validated; raises RecordingError naming the file."""
    folder = dataset_folder(config)
    data = folder / "data"
    if not (data / "metadata.json").is_file():
        raise DatasetFileError(data / "metadata.json", f"missing: no Minari dataset {config.dataset_id!r} under "
                                                     f"{folder.parent}")  # fmt: skip
    files_inside_source(folder, "data")  # minari opens them: check first that none leads out of the dataset
    try:
        dataset = minari.MinariDataset(data)
    except Exception as err:  # noqa: BLE001 - minari raises bare ValueError/KeyError/OSError on bad files
        raise DatasetFileError(data, f"Minari cannot open it ({type(err).__name__}: {err})") from err
    env_id = config.env_id or (dataset.env_spec.id if dataset.env_spec is not None else "unknown")
    episodes = []
    for episode, meta in _episodes_of(dataset, data):
        what = f"episode {episode.id}"
        saved = saved_metadata(meta.get(OUR_METADATA), data, what)
        where = data / saved.get("episode_name", f"episode_{int(episode.id):06d}")
        observations, parts = _flat(episode.observations, where, what)
        actions = np.asarray(episode.actions)
        if observations.ndim != 2 or actions.ndim != 2 or len(observations) != len(actions) + 1:
            raise RecordingError(where, f"{what}: {observations.shape} observations for {actions.shape} actions "
                                        f"(Minari stores T + 1 observations for T actions)")  # fmt: skip
        infos = episode.infos or {}
        ours = np.asarray(infos[OUR_ACTIONS]) if OUR_ACTIONS in infos else None
        if ours is not None and ours.shape == (len(observations), actions.shape[1]):
            # our own export: every state's action, the last one included; Minari's actions must be the same
            if not np.array_equal(ours[:-1].astype(actions.dtype), actions):
                step = int(np.flatnonzero((ours[:-1].astype(actions.dtype) != actions).any(axis=1))[0])
                raise RecordingError(where, f"{what}: actions and infos/{OUR_ACTIONS} (our export's copy) disagree from "
                                            f"step {step}; one of them was edited, and neither is taken")  # fmt: skip
            actions = ours
        else:
            actions = np.concatenate([actions, np.zeros((1, actions.shape[1]), actions.dtype)])
        extra = {**(saved.get("extra") or {}), "minari_id": int(episode.id)}
        record = imported_episode(where, observations, actions, env_id=saved.get("env_id", env_id),
                                  fps=saved.get("fps", config.fps), seed=_plain_int(meta.get("seed")),
                                  source=saved.get("source", f"{FORMAT}:{config.dataset_id}"), extra=extra,
                                  what=what)  # fmt: skip
        record["observation_parts"] = parts
        episodes.append(record)
    if len(episodes) != dataset.total_episodes:
        raise DatasetFileError(
            data, f"metadata says {dataset.total_episodes} episodes, {len(episodes)} were read"
        )
    return ImportedEpisodes(folder, FORMAT, episodes)


def _plain_int(value: object) -> object:
    """A NumPy integer (as HDF5 metadata reads back) as a Python int; anything else as it is."""
    return int(value) if isinstance(value, np.integer) else value


def _episodes_of(dataset: minari.MinariDataset, data: Path):
    """(episode, its metadata) of every episode; an episode minari cannot read is a
    DatasetFileError naming the dataset, not minari's bare KeyError."""
    try:
        metas = list(dataset.storage.get_episode_metadata(dataset.episode_indices))
        yield from zip(dataset.iterate_episodes(), metas, strict=True)
    except (KeyError, ValueError, OSError) as err:
        raise DatasetFileError(data, f"Minari cannot read an episode ({type(err).__name__}: {err})") from err


@contextmanager
def _datasets_path(root: Path):
    """minari reads $MINARI_DATASETS_PATH on every call: point it at `root` for a while."""
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def _box(size: int) -> gym.spaces.Box:
    return gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)


def write_minari(steps: pa.Table, episodes: pa.Table, config: MinariConfig, data_format: str = "hdf5",
                 description: str = "exported by cbet-pipeline") -> Path:  # fmt: skip
    """Our tables as a Minari dataset at <root>/<dataset_id>, published whole (built in a stage
    beside it, then renamed into place; an existing dataset there is replaced only then)."""
    target = dataset_folder(config)
    state, action = column_to_numpy(steps, "state"), column_to_numpy(steps, "action")
    first, length = episodes.column("first_row").to_numpy(), episodes.column("length").to_numpy()
    if (length < 2).any():
        raise ValueError(f"Minari needs at least one transition per episode; episode "
                         f"{int(np.flatnonzero(length < 2)[0])} has {int(length.min())} step")  # fmt: skip
    metas = exported_metadata(episodes)
    buffers = []
    for i, (start, n) in enumerate(zip(first, length)):
        s, a = state[start : start + n], action[start : start + n]
        buffers.append(EpisodeBuffer(id=i, seed=metas[i].get("seed"), observations=s, actions=a[:-1],
                                     rewards=np.zeros(n - 1), terminations=np.zeros(n - 1, bool),
                                     truncations=np.arange(n - 1) == n - 2, infos={OUR_ACTIONS: a}))  # fmt: skip
    root = datasets_root(config.datasets_path)
    stage = new_stage(target)  # a hidden sibling: minari builds the dataset under it as its root
    try:
        with _datasets_path(stage):
            created = minari.create_dataset_from_buffers(
                config.dataset_id, buffers, observation_space=_box(state.shape[1]), action_space=_box(action.shape[1]),
                data_format=data_format, algorithm_name="scripted play (cbet-pipeline)", author="cbet-pipeline",
                author_email="n/a", code_permalink="https://github.com/cbet-pipeline", description=description,
            )  # fmt: skip
            created.storage.update_episode_metadata(
                [{OUR_METADATA: json.dumps(m, sort_keys=True)} for m in metas]
            )
        namespace = Path(config.dataset_id).parent
        for parent in [namespace, *namespace.parents][:-1]:  # minari's namespace files, where missing
            made, wanted = (
                stage / parent / "namespace_metadata.json",
                root / parent / "namespace_metadata.json",
            )
            if made.is_file() and not wanted.exists():
                shutil.copyfile(made, wanted)
        publish_directory(stage / config.dataset_id, target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return target
