"""The raw recording format shared by the simulator recorder and real robot loggers."""

from cbet_pipeline.recording.episode import (
    SCHEMA_VERSION,
    CameraSpec,
    DatasetFileError,
    EpisodeWriter,
    RawEpisode,
    RecordingError,
    RecordingSet,
    link_roots,
    list_episode_dirs,
    read_episode,
    read_metadata,
    read_streams,
    validate_metadata,
)
from cbet_pipeline.recording.video import VideoCursor, VideoError, VideoWriter, check_video, read_video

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
