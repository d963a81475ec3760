"""Play data in the field's formats, read into the episodes the table builder takes.

Each reader validates its whole source before it returns (so a bad file writes nothing) and
raises `RecordingError` naming the file and the problem. What a format's observation means
for a dataset (kitchen: BeT's 60-D arrays, Minari's 59-D) is the dataset description's
business (`DatasetDescription.import_episode`), not the reader's.
"""

from cbet_pipeline.data.foreign.base import (
    ForeignSource,
    ImportedEpisodes,
    ImportedVideo,
    TablesExport,
    imported_episode,
)
from cbet_pipeline.data.foreign.bet import BetArraysConfig, read_bet_arrays

__all__ = [
    "BetArraysConfig",
    "ForeignSource",
    "ImportedEpisodes",
    "ImportedVideo",
    "TablesExport",
    "imported_episode",
    "read_bet_arrays",
]
