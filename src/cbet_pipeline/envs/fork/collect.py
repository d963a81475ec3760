"""Record scripted driving on the fork road into raw episode folders, on several processes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cbet_pipeline.envs.collection import collect_episodes
from cbet_pipeline.envs.fork.driver import DriverConfig, ScriptedDriver
from cbet_pipeline.envs.fork.env import (
    ACTION_NAMES,
    ENV_ID,
    IN_GOAL,
    OFF_ROAD,
    ON_LEFT,
    ON_RIGHT,
    STATE_NAMES,
    ForkRoadConfig,
    ForkRoadEnv,
)
from cbet_pipeline.envs.fork.road import ROUTE_NAMES
from cbet_pipeline.recording import CameraSpec, EpisodeWriter

SOURCE = "sim:fork-scripted-driver"


@dataclass(frozen=True)
class CollectConfig:
    num_episodes: int = 200  # the paper's 200 demonstrations
    seed: int = 0
    workers: int = 2
    camera_size: int = 96
    cameras: tuple[str, ...] = ("topdown",)
    max_steps: int = 350
    video_crf: int = 0  # 0 is lossless
    agent: DriverConfig = field(default_factory=DriverConfig)


@dataclass
class CollectSummary:
    episodes: int
    steps: int
    wall_s: float
    steps_per_s: float
    success_rate: float  # reached the goal area on the chosen route without leaving the road
    episodes_per_route: dict[str, int]
    mean_episode_length: float

    def describe(self) -> str:
        return (f"collected {self.episodes} episodes, {self.steps} steps at {self.steps_per_s:.0f} steps/s "
                f"(camera included); driver success {self.success_rate:.3f}")  # fmt: skip

    def metrics(self) -> dict[str, float]:
        out = {"episodes": float(self.episodes), "steps": float(self.steps), "wall_s": self.wall_s,
               "steps_per_s": self.steps_per_s, "success_rate": self.success_rate,
               "mean_episode_length": self.mean_episode_length}  # fmt: skip
        out.update({f"{name}_episodes": float(n) for name, n in self.episodes_per_route.items()})
        return out


def route_of_seed(seed: int) -> int:
    """The route (0 left, 1 right) a drive with this seed takes: `drive_episode`'s first draw."""
    return int(np.random.default_rng([seed, 1]).integers(2))


def drive_episode(env: ForkRoadEnv, seed: int, max_steps: int, agent: DriverConfig, on_step=None,
                  route: int | None = None, reset_seed: int | None = None) -> dict:  # fmt: skip
    """One scripted episode: the driver's route (unless given) and noise drawn from `seed`, the start
    from `reset_seed` (default `seed`); `on_step(t, state, action)` sees every recorded step (the final
    state with a zero action last). Returns its outcome."""
    rng = np.random.default_rng([seed, 1])
    drawn = int(rng.integers(2))  # route_of_seed's draw, always made, so the noise after it is the same
    route = drawn if route is None else int(route)
    state, info = env.reset(seed=seed if reset_seed is None else reset_seed)
    driver = ScriptedDriver(env, route, rng, agent)
    visited = np.zeros(2, dtype=bool)
    step = 0
    while True:
        visited |= state[[ON_LEFT, ON_RIGHT]] > 0
        finished = bool(state[IN_GOAL] or state[OFF_ROAD] or env.vehicle.crashed) or step >= max_steps - 1
        # the last recorded step holds the final state with a zero action, so a goal taken from an
        # episode's last frames shows where the car ended up
        action = np.zeros(2, dtype=np.float32) if finished else driver.act(env)
        if on_step is not None:
            on_step(step, state, action)
        if finished:
            break
        state, _, _, _, info = env.step(action)
        step += 1
    success = bool(state[IN_GOAL] and not state[OFF_ROAD] and visited[route] and not visited[1 - route])
    return {"route": route, "route_name": ROUTE_NAMES[route], "num_steps": step + 1, "success": success,
            "score": float(success),
            "final_state": state.tolist()}  # fmt: skip


def scripted_play(metadata: dict, seed: int, max_steps: int) -> np.ndarray:
    """The driver taking a recorded episode's route again from its start (noise from `seed`): states [T, D]."""
    env = ForkRoadEnv(render_mode=None, cameras=(), config=ForkRoadConfig(max_episode_steps=max_steps))
    states: list[np.ndarray] = []
    route = int(metadata.get("extra", {}).get("mode", 0))
    drive_episode(env, seed, max_steps, DriverConfig(), on_step=lambda t, s, a: states.append(s.copy()), route=route,
                  reset_seed=int(metadata["seed"]))  # fmt: skip
    env.close()
    return np.stack(states)


def record_episode(env: ForkRoadEnv, episode_dir: Path, seed: int, config: CollectConfig) -> dict:
    """Drive one episode and write it; returns its outcome."""
    cameras = [CameraSpec(c, config.camera_size, config.camera_size, crf=config.video_crf,
                          metres_per_pixel=env.metres_per_pixel(c)) for c in config.cameras]  # fmt: skip
    fps = env.fork.control_hz
    route = route_of_seed(seed)
    writer = EpisodeWriter(episode_dir, env_id=ENV_ID, fps=fps, seed=seed, cameras=cameras,
                           state_names=list(STATE_NAMES), action_names=list(ACTION_NAMES), source=SOURCE,
                           extra={"mode": route, "mode_name": ROUTE_NAMES[route]})  # fmt: skip
    with writer:

        def write(step: int, state: np.ndarray, action: np.ndarray) -> None:
            writer.add_step(step / fps, state, action, env.render_cameras() if cameras else {})

        outcome = drive_episode(env, seed, config.max_steps, config.agent, on_step=write, route=route)
        writer.close(extra={"outcome": outcome})
    return outcome


# ---------------------------------------------------------------- parallel collection
def _make_env(config: CollectConfig) -> ForkRoadEnv:
    return ForkRoadEnv(camera_size=config.camera_size, cameras=config.cameras,
                       config=ForkRoadConfig(max_episode_steps=config.max_steps))  # fmt: skip


def collect_play_dataset(out_dir: str | Path, config: CollectConfig) -> CollectSummary:
    """Write `config.num_episodes` episodes into `out_dir` using `config.workers` processes."""
    results, wall = collect_episodes(out_dir, config, _make_env, record_episode)
    steps = sum(r["num_steps"] for r in results)
    return CollectSummary(
        episodes=len(results), steps=steps, wall_s=wall, steps_per_s=steps / wall if wall > 0 else float("nan"),
        success_rate=float(np.mean([r["success"] for r in results])) if results else float("nan"),
        episodes_per_route={name: sum(r["route"] == i for r in results) for i, name in enumerate(ROUTE_NAMES)},
        mean_episode_length=steps / max(len(results), 1),
    )  # fmt: skip
