"""Play data in another format as the `raw_recordings` of a dataset: each class reads one
format, read-only (the project never writes into someone else's dataset).

Select one in the catalog, e.g. in conf/local/catalog.yml:

    kitchen.raw_recordings:
      type: cbet_pipeline.datasets.foreign.BetArraysDataset
      path: data/01_raw/kitchen_bet
"""

from __future__ import annotations

from typing import Any

from kedro.io import DatasetError

from cbet_pipeline.data.foreign import (
    BetArraysConfig,
    ForeignSource,
    ImportedEpisodes,
    TablesExport,
    read_bet_arrays,
)
from cbet_pipeline.data.foreign.lerobot import LeRobotConfig, LeRobotVideoConfig, read_lerobot, write_lerobot
from cbet_pipeline.data.foreign.minari import MinariConfig, dataset_folder, read_minari, write_minari
from cbet_pipeline.datasets.base import PathDataset


class ForeignDataset(PathDataset):
    """A read-only folder in another format; `_read` turns it into validated episodes."""

    format_name = ""

    def load(self) -> ForeignSource:
        if not self._path.exists():
            raise DatasetError(f"{self._path}: no {self.format_name} dataset here")
        return ForeignSource(self._path, self.format_name, self._read)

    def _read(self) -> ImportedEpisodes:
        raise NotImplementedError

    def save(self, data: Any) -> None:
        raise DatasetError(
            f"{self._path}: a {self.format_name} source is read-only (export writes to its own path)"
        )

    def _exists(self) -> bool:
        return self._path.exists()


class BetArraysDataset(ForeignDataset):
    """BeT's relay-kitchen arrays (`data.foreign.bet`)."""

    format_name = "BeT relay-kitchen"

    def __init__(self, path: str, env_id: str = "FrankaKitchen-v1", fps: float = 12.5, time_axis: int | None = None,
                 metadata: dict[str, Any] | None = None):  # fmt: skip
        super().__init__(path, metadata)
        self._config = BetArraysConfig(env_id=env_id, fps=fps, time_axis=time_axis)

    def _read(self) -> ImportedEpisodes:
        return read_bet_arrays(self._path, self._config)


class MinariSourceDataset(ForeignDataset):
    """A local Minari dataset (`data.foreign.minari`), by id under `datasets_path`
    ($MINARI_DATASETS_PATH when null). Its folder is what the DVC stage depends on."""

    format_name = "Minari"

    def __init__(self, dataset_id: str, datasets_path: str | None = None, fps: float = 12.5,
                 env_id: str | None = None, metadata: dict[str, Any] | None = None):  # fmt: skip
        self._config = MinariConfig(
            dataset_id=dataset_id, datasets_path=datasets_path, fps=fps, env_id=env_id
        )
        super().__init__(str(dataset_folder(self._config)), metadata)

    def _read(self) -> ImportedEpisodes:
        return read_minari(self._config)


class LeRobotSourceDataset(ForeignDataset):
    """A LeRobot v3 dataset folder (`data.foreign.lerobot`), its state and action features
    named by `state_key` and `action_key`."""

    format_name = "LeRobot v3"

    def __init__(self, path: str, state_key: str = "observation.state", action_key: str = "action",
                 camera_keys: dict[str, str] | None = None, env_id: str | None = None,
                 metadata: dict[str, Any] | None = None):  # fmt: skip
        super().__init__(path, metadata)
        self._config = LeRobotConfig(state_key=state_key, action_key=action_key, camera_keys=dict(camera_keys or {}),
                                     env_id=env_id)  # fmt: skip

    def _read(self) -> ImportedEpisodes:
        return read_lerobot(self._path, self._config)


class ExportDataset(PathDataset):
    """Where the `export` pipeline writes a dataset in another format; `load` gives the folder."""

    def load(self) -> str:
        if not self._path.exists():
            raise DatasetError(f"{self._path}: not exported yet (run the export pipeline)")
        return str(self._path)

    def save(self, data: TablesExport) -> None:
        if not isinstance(data, TablesExport):
            raise DatasetError(f"{self._path}: expected TablesExport, got {type(data).__name__}")
        self._write(data)

    def _write(self, data: TablesExport) -> None:
        raise NotImplementedError

    def _exists(self) -> bool:
        return self._path.exists()


class MinariExportDataset(ExportDataset):
    """A Minari dataset `dataset_id` under `datasets_path` (HDF5 or Arrow), written whole."""

    def __init__(self, dataset_id: str, datasets_path: str, data_format: str = "hdf5",
                 metadata: dict[str, Any] | None = None):  # fmt: skip
        self._config = MinariConfig(dataset_id=dataset_id, datasets_path=datasets_path)
        self._data_format = data_format
        super().__init__(str(dataset_folder(self._config)), metadata)

    def _write(self, data: TablesExport) -> None:
        write_minari(data.steps, data.episodes, self._config, data_format=self._data_format)


class LeRobotExportDataset(ExportDataset):
    """A LeRobot v3 folder, written whole, cameras encoded as `video` says (LeRobotVideoConfig's
    fields; lerobot's own AV1 settings by default)."""

    def __init__(
        self, path: str, video: dict[str, Any] | None = None, metadata: dict[str, Any] | None = None
    ):
        super().__init__(path, metadata)
        self._video = LeRobotVideoConfig(**(video or {}))

    def _write(self, data: TablesExport) -> None:
        write_lerobot(data.steps, data.episodes, self._path, data.state_names, data.action_names,
                      raw_root=data.raw_root, video=self._video)  # fmt: skip
