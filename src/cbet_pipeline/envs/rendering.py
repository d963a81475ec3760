"""Headless MuJoCo renderers, created in a way that coexists with PyTorch in one process."""

from __future__ import annotations

import importlib.util
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless by default; set MUJOCO_GL=osmesa to change
import mujoco  # noqa: E402

_triton_loaded = False


def _load_triton_first() -> None:
    """Mesa's software GL driver and Triton (imported by every torch optimizer via
    torch._dynamo) each carry their own LLVM. Importing Triton after Mesa is loaded
    segfaults; importing it before is fine. So load it first when it is installed."""
    global _triton_loaded
    if not _triton_loaded and importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401

    _triton_loaded = True


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    _load_triton_first()
    return mujoco.Renderer(model, height, width)
