"""A second dataset for the tests, written only against `envs.task`: a point that reaches one of
three corners of a cube, sometimes lighting a lamp on the way. Other state and action sizes
than block push (4 and 3), a score out of 2 (corner reached, lamp as in the goal), goals from
the random future, no play modes, no cameras (`TOY_CAMERA`: the same with a top-view camera,
for the visual chain). Nothing in the stages is written for it."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from kedro.config import OmegaConfigLoader

from cbet_pipeline.envs.task import DatasetDescription, EvaluationProtocol, Simulator
from cbet_pipeline.recording import CameraSpec, EpisodeWriter
from cbet_pipeline.recording.video import VideoWriter
from cbet_pipeline.settings import CONFIG_LOADER_ARGS

PROJECT_ROOT = Path(__file__).resolve().parents[1]

ENV_ID = "cbet-tests/PointReach-v0"
CORNERS = np.array([[0.8, 0.8, 0.0], [-0.8, 0.8, 0.0], [0.0, -0.8, 0.8]], np.float32)
SWITCH = np.array([0.0, 0.0, -0.8], np.float32)
REACH_RADIUS, SWITCH_RADIUS, MAX_SPEED = 0.25, 0.25, 0.12
CONTROL_HZ = 10.0


def outcomes(states: np.ndarray) -> np.ndarray:
    """[..., 2] int: the corner the point is in (or -1), and whether the lamp is lit."""
    states = np.asarray(states, np.float32)
    d = np.linalg.norm(states[..., None, :3] - CORNERS, axis=-1)  # [..., 3]
    corner = np.where(d.min(-1) < REACH_RADIUS, d.argmin(-1), -1)
    return np.stack([corner, (states[..., 3] > 0.5).astype(np.int64)], axis=-1).astype(np.int64)


def goal_scores(achieved: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """0..2: one for the goal's corner, one for the goal's lamp state."""
    return ((achieved[:, 0] == goal[:, 0]) & (goal[:, 0] >= 0)).astype(float) + (achieved[:, 1] == goal[:, 1])


def is_goal(achieved: np.ndarray) -> np.ndarray:
    return achieved[:, 0] >= 0


class PointReachEnv:
    """The Gymnasium-style environment the rollout pool steps."""

    def __init__(self, camera_size: int = 32, cameras: tuple[str, ...] = (), max_steps: int = 60):
        self.camera_size, self.max_steps = camera_size, max_steps
        self.state = np.zeros(4, np.float32)
        self.steps = 0

    def reset(self, *, seed: int | None = None) -> tuple[np.ndarray, dict]:
        rng = np.random.default_rng(seed)
        self.state = np.concatenate([rng.uniform(-0.2, 0.2, 3), [0.0]]).astype(np.float32)
        self.steps = 0
        return self.state.copy(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        move = np.clip(np.asarray(action, np.float32), -MAX_SPEED, MAX_SPEED)
        self.state[:3] = np.clip(self.state[:3] + move, -1.0, 1.0)
        if np.linalg.norm(self.state[:3] - SWITCH) < SWITCH_RADIUS:
            self.state[3] = 1.0
        self.steps += 1
        return self.state.copy(), 0.0, False, self.steps >= self.max_steps, {}

    def render_camera(self, camera: str) -> np.ndarray:
        frame = np.zeros((self.camera_size, self.camera_size, 3), np.uint8)
        x, y = ((self.state[:2] + 1) / 2 * (self.camera_size - 1)).astype(int)
        frame[y, x] = (255, 255, 0) if self.state[3] > 0.5 else (255, 255, 255)
        return frame

    def close(self) -> None:
        pass


def make_env(camera_size: int, cameras: tuple[str, ...], max_steps: int) -> PointReachEnv:
    return PointReachEnv(camera_size, cameras, max_steps)


class PointVideo:
    """A top view of the point, the goal's position drawn in red."""

    def __init__(
        self, env: PointReachEnv, path: str | Path, goal_state: np.ndarray | None, size: int, fps: float
    ):
        self.path, self.goal = Path(path), goal_state
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = VideoWriter(self.path, size, size, fps)

    def capture(self, env: PointReachEnv) -> None:
        frame = env.render_camera("top")
        if self.goal is not None:
            x, y = ((np.asarray(self.goal[:2]) + 1) / 2 * (frame.shape[0] - 1)).astype(int)
            frame[y, x] = (255, 0, 0)
        self._writer.write(frame)

    def close(self) -> Path:
        self._writer.close()
        return self.path


@dataclass
class ToyCollectResult:
    lengths: list[int] = field(default_factory=list)
    reached: list[bool] = field(default_factory=list)

    def metrics(self) -> dict[str, float]:
        return {"episodes": float(len(self.lengths)), "steps": float(sum(self.lengths)),
                "reach_rate": float(np.mean(self.reached))}  # fmt: skip

    def describe(self) -> str:
        return f"{len(self.lengths)} toy episodes, {sum(self.lengths)} steps"


def collect(out_dir: Path, params: dict[str, Any]) -> ToyCollectResult:
    """A noisy scripted reacher: to the switch first half of the time, then to a random corner;
    with `dwell_steps`, it then stays that many steps where it arrived (zero actions), so that
    the data shows stopping at a goal as well as heading for it."""
    result = ToyCollectResult()
    dwell = int(params.get("dwell_steps", 0))
    size = int(params.get("camera_size", 32))
    cameras = [CameraSpec(name, size, size) for name in params.get("cameras", [])]
    env = PointReachEnv(camera_size=size, max_steps=int(params["max_steps"]))
    for i in range(int(params["num_episodes"])):
        seed = int(params["seed"]) * 1000 + i
        rng = np.random.default_rng([seed, 1])
        obs, _ = env.reset(seed=seed)
        targets = ([SWITCH] if rng.random() < 0.5 else []) + [CORNERS[rng.integers(3)]]
        with EpisodeWriter(out_dir / f"episode_{i:06d}", env_id=ENV_ID, fps=CONTROL_HZ, seed=seed, cameras=cameras,
                           state_names=["x", "y", "z", "lamp"], action_names=["dx", "dy", "dz"],
                           source="tests.toy_dataset") as writer:  # fmt: skip
            arrived = None
            for t in range(env.max_steps):
                while targets and np.linalg.norm(obs[:3] - targets[0]) < 0.1:
                    targets.pop(0)
                if not targets and arrived is None:
                    arrived = t
                done = (not targets and t >= arrived + dwell) or t == env.max_steps - 1
                action = (
                    np.zeros(3, np.float32)
                    if done or not targets
                    else np.clip(targets[0] - obs[:3] + rng.normal(0, 0.02, 3), -MAX_SPEED, MAX_SPEED).astype(
                        np.float32
                    )
                )
                writer.add_step(
                    t / CONTROL_HZ, obs, action, {c.name: env.render_camera(c.name) for c in cameras}
                )
                if done:
                    break
                obs, *_ = env.step(action)
        result.lengths.append(t + 1)
        result.reached.append(not targets)
    return result


TOY = DatasetDescription(
    name="toy",
    state_names=("x", "y", "z", "lamp"),
    action_names=("dx", "dy", "dz"),
    outcome_names=("corner", "lamp"),
    max_score=2.0,
    outcomes=outcomes,
    goal_scores=goal_scores,
    is_goal=is_goal,
    goal_rule="random_future",
    probe_dims=(0, 1, 2),
    probe_point_size=3,  # one 3-D point
    goal_reached_distance=REACH_RADIUS,  # every dimension: the point's place and the lamp
    evaluation=EvaluationProtocol(num_goals=2, rollouts_per_goal=1, max_steps=20),
    simulator=Simulator(
        env_id=ENV_ID, control_hz=CONTROL_HZ, make_env=make_env, goal_video=PointVideo, collect=collect
    ),  # fmt: skip
)

# the same recordings as a dataset without a simulator (a real robot's logs): offline stages only
TOY_OFFLINE = DatasetDescription(**{**TOY.__dict__, "name": "toy_offline", "simulator": None})
# the same world filmed from above: the visual chain's stages
TOY_CAMERA = DatasetDescription(
    **{**TOY.__dict__, "name": "toy_camera", "cameras": ("top",), "proprio_dims": (0, 1, 2)}
)


def toy_parameters(name: str = "toy") -> dict[str, Any]:
    """The tiny block-push parameters with what differs for the toy: its collector, no cameras,
    no block-push keep-masks, its goal rule and its registry name."""
    loader = OmegaConfigLoader(str(PROJECT_ROOT / "conf"), env="tiny", **CONFIG_LOADER_ARGS)
    params = copy.deepcopy(loader["parameters"]["blockpush"])
    params["collect"] = {"num_episodes": 8, "max_steps": 60, "seed": 0}
    params["bins"]["k"] = 8
    for model in (
        params["train"]["model"],
        *(m["model"] for m in params["compare"]["methods"].values() if "model" in m),
    ):
        model["obs_keep"] = model["goal_keep"] = None  # every toy dimension
    params["train"].update(goal_rule="random_future", registered_model_name=f"cbet-{name}-tiny")
    params["evaluate"].update(
        num_goals=2, max_steps=20, videos=1, camera_size=32, workers=1, outcome_goals=False
    )  # the toy builds no goal from an outcome
    params["compare"]["common"].update(num_goals=2, parallel_seeds=1)
    params["compare"]["common"]["evaluate"].update(max_steps=10, camera_size=32, workers=1)
    if name == "toy_camera":  # the visual chain on 48-pixel top views
        params["collect"].update(cameras=["top"], camera_size=48)
        params["train_visual"]["model"].update(obs_keep=None, goal_keep=None)
        params["evaluate_visual"].update(num_goals=2, max_steps=10, videos=1, camera_size=48, workers=1)
    return params
