"""MP4 video streams of camera frames, written and read with PyAV (FFmpeg in the wheel).

The default codec is H.264 in its RGB flavour at constant rate factor 0: lossless, so a
simulated recording round-trips bit for bit. A real robot logger may use lossy H.264
(`crf` > 0 or the `libx264` codec); the reader handles both.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

# SVT-AV1 (LeRobot's codec) prints a banner per file at its default level
os.environ.setdefault("SVT_LOG", "1")


class VideoError(ValueError):
    """A video file that cannot be decoded or does not hold what its metadata claims."""


def _frame_rate(fps: float) -> Fraction:
    """The stream's exact rate: 12.5 fps is 25/2, not 12 or 13."""
    rate = Fraction(fps).limit_denominator(1001)
    if abs(float(rate) - fps) > 1e-9 or rate <= 0:
        raise ValueError(f"fps {fps} is not a positive rational rate")
    return rate


class VideoWriter:
    """Streams RGB uint8 frames of one fixed size into an MP4 file."""

    def __init__(
        self,
        path: str | Path,
        width: int,
        height: int,
        fps: float,
        codec: str = "libx264rgb",
        crf: int = 0,
        preset: str | None = "ultrafast",
        pix_fmt: str | None = None,
        gop: int | None = None,
    ):
        """`pix_fmt` None: rgb24 for libx264rgb, yuv420p otherwise; `gop` None: the codec's
        keyframe interval (LeRobot writes 2, so that a frame seeks fast)."""
        self.path = Path(path)
        self.width, self.height = int(width), int(height)
        options = {"crf": str(crf)}
        if preset is not None:
            options["preset"] = str(preset)
        if gop is not None:
            options["g"] = str(gop)
        self._container = av.open(str(self.path), mode="w")
        self._stream = self._container.add_stream(codec, rate=_frame_rate(fps), options=options)
        self._stream.width, self._stream.height = self.width, self.height
        self._stream.pix_fmt = pix_fmt or ("rgb24" if codec == "libx264rgb" else "yuv420p")
        self.frames_written = 0

    def write(self, frame: np.ndarray) -> None:
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(
                f"{self.path.name}: frame must be uint8 {(self.height, self.width, 3)}, "
                f"got {frame.dtype} {frame.shape}"
            )
        video_frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")
        for packet in self._stream.encode(video_frame):
            self._container.mux(packet)
        self.frames_written += 1

    def close(self) -> None:
        if self._container is None:
            return
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        self._container = None

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


TIMESTAMP_TOLERANCE_S = 1e-4  # how far a frame's time may sit from k / fps (LeRobot's own tolerance)


def _checked_frames(
    path: Path, expected_frames: int | None, size: tuple[int, int] | None, fps: float | None = None
) -> Iterator[av.VideoFrame]:
    """Decode one frame at a time, checking each as it comes: its size against `size`
    (width, height), the running count against `expected_frames`, stopping at the first
    frame too many, and (with `fps`) its time against k / fps, so that a video at another
    rate is refused rather than silently resampled. A video never has to fit in memory to be
    validated."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise VideoError(f"{path}: video file is missing") from None
    except OSError as err:
        raise VideoError(f"{path}: video file cannot be opened ({err.strerror})") from err
    if not stat.S_ISREG(info.st_mode):  # a folder, or a device such as /dev/zero that never ends
        raise VideoError(f"{path}: not a regular file")
    count, start = 0, 0.0
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise VideoError(f"{path}: no video stream")
            for frame in container.decode(video=0):
                count += 1
                if expected_frames is not None and count > expected_frames:
                    raise VideoError(
                        f"{path}: video has more frames than the {expected_frames} steps of the streams "
                        f"(stopped decoding at frame {count}; mismatched recording)"
                    )
                if size is not None and (frame.width, frame.height) != tuple(size):
                    raise VideoError(
                        f"{path}: frames are {frame.width}x{frame.height} (frame {count - 1}), "
                        f"metadata says {size[0]}x{size[1]}"
                    )
                if fps is not None:
                    if frame.time is None:
                        raise VideoError(f"{path}: frame {count - 1} has no timestamp")
                    if count == 1:
                        start = frame.time
                    at = frame.time - start
                    if abs(at - (count - 1) / fps) > TIMESTAMP_TOLERANCE_S:
                        raise VideoError(
                            f"{path}: frame {count - 1} is at {at:.6f} s, not {(count - 1) / fps:.6f} s at {fps:g} fps "
                            "(the video's rate differs from the dataset's; frames are not resampled)"
                        )
                yield frame
    except VideoError:
        raise
    except (av.error.FFmpegError, OSError, ValueError) as err:  # corrupt or truncated container
        raise VideoError(f"{path}: cannot decode video ({err})") from err
    if count == 0:
        raise VideoError(f"{path}: video holds no frames")
    if expected_frames is not None and count != expected_frames:
        raise VideoError(
            f"{path}: video has {count} frames but the streams have {expected_frames} steps "
            "(truncated or mismatched recording)"
        )


def check_video(
    path: str | Path, expected_frames: int, size: tuple[int, int] | None = None, fps: float | None = None
) -> int:
    """Decode a whole MP4 without keeping its pixels (constant memory); returns the frame count.

    Raises VideoError naming the file unless it decodes cleanly into `expected_frames`
    frames of `size` (width, height), frame k at k / `fps` when given.
    """
    count = 0
    for _ in _checked_frames(Path(path), expected_frames, size, fps):
        count += 1
    return count


def read_video(
    path: str | Path, expected_frames: int | None = None, size: tuple[int, int] | None = None
) -> np.ndarray:
    """All frames of an MP4 as uint8 [N, H, W, 3]; raises VideoError naming the file."""
    frames = [f.to_ndarray(format="rgb24") for f in _checked_frames(Path(path), expected_frames, size)]
    return np.stack(frames)


class VideoCursor:
    """Frames of one MP4 by number, decoded forward: rows ask for frames in increasing order
    (a file shared by several episodes, as in LeRobot v3, is then decoded once), and a
    request behind the current position reopens the file. Only the frames asked for are kept."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._frames: Iterator[av.VideoFrame] | None = None
        self._next = 0  # the number of the frame `_frames` yields next

    def frames(self, numbers: np.ndarray) -> np.ndarray:
        """uint8 [len(numbers), H, W, 3]: frame `numbers[i]` of the file; numbers must not decrease."""
        numbers = np.asarray(numbers, dtype=np.int64)
        if len(numbers) == 0:
            raise ValueError(f"{self.path}: no frame numbers asked for")
        if (np.diff(numbers) < 0).any():
            raise ValueError(f"{self.path}: frame numbers must not decrease")
        if self._frames is None or numbers[0] < self._next:
            self.close()
            self._frames, self._next = _checked_frames(self.path, None, None), 0
        out: np.ndarray | None = None
        last: np.ndarray | None = None
        for i, number in enumerate(numbers):
            while self._next <= number:
                frame = next(self._frames, None)
                if frame is None:
                    self.close()
                    raise VideoError(
                        f"{self.path}: has {self._next} frames; frame {int(number)} is asked for"
                    )
                self._next += 1
                if self._next > number:
                    last = frame.to_ndarray(format="rgb24")
            if out is None:
                out = np.empty((len(numbers), *last.shape), dtype=np.uint8)
            out[i] = last
        return out

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()  # leaves the generator's `with av.open(...)`
            self._frames = None

    def __enter__(self) -> VideoCursor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
