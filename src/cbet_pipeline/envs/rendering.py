"""Headless MuJoCo renderers, created in a way that coexists with PyTorch in one process."""

from __future__ import annotations

import importlib.util
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless by default; set MUJOCO_GL=osmesa to change
# Mesa's software rasteriser (llvmpipe) starts one thread per core for every context; the
# rollout and collect workers are already one process per core, so more threads only fight
# them. Read when Mesa loads, so it must be set before the first context.
os.environ.setdefault("LP_NUM_THREADS", "1")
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


def fit_offscreen_buffer(model: mujoco.MjModel, height: int, width: int) -> None:
    """Make the model's offscreen buffer just large enough for `height` x `width` frames, with
    no shadow map and no multisampling: scenes written for a screen (Franka Kitchen asks for
    2560 x 1920, 8 samples and 4096-pixel shadow maps) render several times slower on a CPU.
    Growing only: a second renderer of another size on the same model still fits."""
    pristine = model.vis.quality.shadowsize != 0 or model.vis.quality.offsamples != 0
    model.vis.global_.offwidth = width if pristine else max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = height if pristine else max(int(model.vis.global_.offheight), height)
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0


def make_small_frame_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A renderer for the small frames policies read (96-224 px) on a CPU: the buffer fitted
    (above), and reflections (half of Franka Kitchen's render time at 96 px), the skybox and
    shadows off in its scene."""
    fit_offscreen_buffer(model, height, width)
    renderer = make_renderer(model, height, width)
    for flag in (
        mujoco.mjtRndFlag.mjRND_REFLECTION,
        mujoco.mjtRndFlag.mjRND_SKYBOX,
        mujoco.mjtRndFlag.mjRND_SHADOW,
    ):
        renderer.scene.flags[flag] = 0
    return renderer


# this process's renderers shared by every model of one scene: (scene key, height, width) -> renderer
_shared_renderers: dict[tuple[object, int, int], mujoco.Renderer] = {}


def shared_small_frame_renderer(
    model: mujoco.MjModel, height: int, width: int, scene: object
) -> mujoco.Renderer:
    """One small-frame renderer per process for every model compiled from the same `scene` (a
    key the caller gives: the same XML and changes). A renderer holds a GL context and its
    buffers, about 250 MB under Mesa for Franka Kitchen: a worker with 40 envs ran out of
    memory with one each. `update_scene(data)` reads the renderer's model beside another
    env's data, which is right when the models are the same scene. The process keeps it."""
    key = (scene, height, width)
    renderer = _shared_renderers.get(key)
    if renderer is None:
        renderer = _shared_renderers[key] = make_small_frame_renderer(model, height, width)
    return renderer
