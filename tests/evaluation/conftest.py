"""A tiny real play dataset (recorded by the scripted agent, then ingested) shared by the tests."""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa
import pytest

from cbet_pipeline.data import IngestConfig, ingest_recordings
from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset


@dataclass(frozen=True)
class TinyDataset:
    steps: pa.Table
    episodes: pa.Table


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> TinyDataset:
    raw = tmp_path_factory.mktemp("evaluation") / "raw"
    collect_play_dataset(raw, CollectConfig(num_episodes=12, workers=2, camera_size=32))
    # split_seed=1 puts 7 of these 12 episodes in validation, so both splits have goals.
    result = ingest_recordings(raw, IngestConfig(workers=1, validation_fraction=0.5, split_seed=1))
    splits = set(result.episodes.column("split").to_pylist())
    assert splits == {"train", "validation"}, splits
    return TinyDataset(result.steps, result.episodes)
