"""The raw recording format shared by the simulator recorder and real robot loggers:
`writer` (episodes written as a logger would, published atomically), `schema` (what
metadata.json must hold), `reader` (every file checked on the way back), `video`."""

from cbet_pipeline.recording.reader import (
    RawEpisode,
    RecordingSet,
    link_roots,
    list_episode_dirs,
    read_episode,
    read_metadata,
    read_streams,
)
from cbet_pipeline.recording.schema import SCHEMA_VERSION, DatasetFileError, RecordingError, validate_metadata
from cbet_pipeline.recording.video import VideoCursor, VideoError, VideoWriter, check_video, read_video
from cbet_pipeline.recording.writer import CameraSpec, EpisodeWriter

__all__ = [
    "SCHEMA_VERSION",
    "CameraSpec",
    "DatasetFileError",
    "EpisodeWriter",
    "RawEpisode",
    "RecordingError",
    "RecordingSet",
    "VideoError",
    "VideoWriter",
    "VideoCursor",
    "check_video",
    "link_roots",
    "list_episode_dirs",
    "read_episode",
    "read_metadata",
    "read_streams",
    "read_video",
    "validate_metadata",
]
