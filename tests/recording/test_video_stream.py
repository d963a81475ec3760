"""Validation decodes videos as a stream: memory stays flat however long the recording is."""

import tracemalloc

import numpy as np
import pytest

from cbet_pipeline.recording import CameraSpec, EpisodeWriter, VideoError, check_video, read_episode

STEPS, SIDE = 300, 96
ALL_FRAMES_BYTES = STEPS * SIDE * SIDE * 3  # 8.3 MB decoded


@pytest.fixture(scope="module")
def long_episode(tmp_path_factory):
    """300 steps of a 96x96 camera: a moving gradient, cheap to encode losslessly."""
    root = tmp_path_factory.mktemp("long")
    ramp = np.add.outer(np.arange(SIDE), np.arange(SIDE)).astype(np.uint8)
    with EpisodeWriter(root / "episode_000000", "test/Env-v0", 10, 0, [CameraSpec("front", SIDE, SIDE)]) as w:
        for t in range(STEPS):
            frame = np.repeat(np.roll(ramp, t, axis=1)[:, :, None], 3, axis=2)
            w.add_step(t * 0.1, np.zeros(4), np.zeros(2), {"front": frame})
    return root / "episode_000000"


def _peak_traced_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_validation_keeps_no_frames_in_memory(long_episode):
    loaded = _peak_traced_bytes(lambda: read_episode(long_episode, load_frames=True))
    validated = _peak_traced_bytes(lambda: read_episode(long_episode, load_frames=False))
    assert loaded >= ALL_FRAMES_BYTES  # tracemalloc sees decoded frames...
    assert validated < ALL_FRAMES_BYTES / 8  # ...and validation holds at most a few of them at once


def test_check_video_counts_frames_and_stops_at_the_first_one_too_many(long_episode):
    assert check_video(long_episode / "front.mp4", expected_frames=STEPS, size=(SIDE, SIDE)) == STEPS
    with pytest.raises(VideoError, match="more frames than the 10 steps .*stopped decoding at frame 11"):
        check_video(long_episode / "front.mp4", expected_frames=10)
    with pytest.raises(VideoError, match="frames are 96x96 .*metadata says 32x24"):
        check_video(long_episode / "front.mp4", expected_frames=STEPS, size=(32, 24))
