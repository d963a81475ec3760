"""The raw recording format shared by the simulator recorder and real robot loggers."""

from cbet_pipeline.recording.episode import (
    SCHEMA_VERSION,
    CameraSpec,
    EpisodeWriter,
    RawEpisode,
    RecordingError,
    RecordingSet,
    list_episode_dirs,
    read_episode,
    read_metadata,
)
from cbet_pipeline.recording.video import VideoError, VideoWriter, read_video

__all__ = [
    "SCHEMA_VERSION",
    "CameraSpec",
    "EpisodeWriter",
    "RawEpisode",
    "RecordingError",
    "RecordingSet",
    "VideoError",
    "VideoWriter",
    "list_episode_dirs",
    "read_episode",
    "read_metadata",
    "read_video",
]
