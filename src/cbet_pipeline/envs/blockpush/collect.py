"""Record scripted play on block push into raw episode folders, on several processes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cbet_pipeline.envs.blockpush.env import ENV_ID, OBS_NAMES, BlockPushMultimodalEnv
from cbet_pipeline.envs.blockpush.play_agent import (
    MODE_NAMES,
    NUM_MODES,
    PlayAgentConfig,
    ScriptedPlayAgent,
    mode_plan,
)
from cbet_pipeline.envs.collection import collect_episodes, episode_seed
from cbet_pipeline.recording import CameraSpec, EpisodeWriter

SOURCE = "sim:blockpush-scripted-play"


@dataclass(frozen=True)
class CollectConfig:
    num_episodes: int = 200
    seed: int = 0
    workers: int = 2
    camera_size: int = 96
    cameras: tuple[str, ...] = ("overhead", "front")
    max_steps: int = 300
    video_crf: int = 0  # 0 is lossless
    agent: PlayAgentConfig = field(default_factory=PlayAgentConfig)


@dataclass
class CollectSummary:
    episodes: int
    steps: int
    wall_s: float
    steps_per_s: float
    push_completion: float
    episodes_per_mode: dict[str, int]
    success_per_mode: dict[str, float]
    mean_episode_length: float

    def describe(self) -> str:
        return (
            f"collected {self.episodes} episodes, {self.steps} steps at {self.steps_per_s:.0f} steps/s "
            f"(all cameras); push completion {self.push_completion:.3f}"
        )

    def metrics(self) -> dict[str, float]:
        out = {
            "episodes": float(self.episodes),
            "steps": float(self.steps),
            "wall_s": self.wall_s,
            "steps_per_s": self.steps_per_s,
            "push_completion": self.push_completion,
            "mean_episode_length": self.mean_episode_length,
        }
        for i, name in enumerate(MODE_NAMES):
            out[f"mode{i}_episodes"] = float(self.episodes_per_mode.get(name, 0))
            out[f"mode{i}_success"] = float(self.success_per_mode.get(name, float("nan")))
        return out


def record_episode(env: BlockPushMultimodalEnv, episode_dir: Path, seed: int, config: CollectConfig) -> dict:
    """Play one episode with the scripted agent and write it; returns its outcome."""
    agent = ScriptedPlayAgent(np.random.default_rng([seed, 1]), config.agent)
    obs, info = env.reset(seed=seed)
    mode = agent.reset()
    cameras = [CameraSpec(c, config.camera_size, config.camera_size, crf=config.video_crf,
                          metres_per_pixel=env.metres_per_pixel(c)) for c in config.cameras]  # fmt: skip
    fps = env.config.control_hz
    writer = EpisodeWriter(
        episode_dir,
        env_id=ENV_ID,
        fps=fps,
        seed=seed,
        cameras=cameras,
        state_names=list(OBS_NAMES),
        action_names=["dx", "dy"],
        source=SOURCE,
        extra={"mode": mode, "mode_name": MODE_NAMES[mode]},
    )
    with writer:
        step = 0
        while True:
            frames = env.render_cameras() if cameras else {}
            finished = info["success"] or agent.done or step >= config.max_steps - 1
            # The last recorded step holds the final state with a "stay" action, so goals
            # taken from an episode's last frames show where the blocks ended up.
            action = np.zeros(2, dtype=np.float32) if finished else agent.act(obs)
            writer.add_step(step / fps, obs, action, frames)
            if finished:
                break
            obs, _, _, _, info = env.step(action)
            step += 1
        plan = mode_plan(mode)
        pushes = agent.outcome(obs, env.config.in_target_radius)
        achieved = [int(t) for t in info["block_target"]]
        outcome = {
            "num_steps": step + 1,
            "score": info["score"],
            "block_target": achieved,
            "planned_block_target": [dict(plan)[0], dict(plan)[1]],
            "plan_achieved": all(achieved[b] == t for b, t in plan),
            "pushes": pushes,
        }
        writer.close(extra={"outcome": outcome})
    return {"mode": mode, **outcome}


# ---------------------------------------------------------------- parallel collection
def _make_env(config: CollectConfig) -> BlockPushMultimodalEnv:
    return BlockPushMultimodalEnv(camera_size=config.camera_size, cameras=config.cameras)


def collect_play_dataset(out_dir: str | Path, config: CollectConfig) -> CollectSummary:
    """Write `config.num_episodes` episodes into `out_dir` using `config.workers` processes."""
    results, wall = collect_episodes(out_dir, config, _make_env, record_episode)
    return summarize(results, wall)


def summarize(results: list[dict], wall_s: float) -> CollectSummary:
    steps = sum(r["num_steps"] for r in results)
    pushes = [p for r in results for p in r["pushes"]]
    per_mode = {name: [r for r in results if r["mode"] == i] for i, name in enumerate(MODE_NAMES)}
    return CollectSummary(
        episodes=len(results),
        steps=steps,
        wall_s=wall_s,
        steps_per_s=steps / wall_s if wall_s > 0 else float("nan"),
        push_completion=float(np.mean([p["in_target"] for p in pushes])) if pushes else float("nan"),
        episodes_per_mode={k: len(v) for k, v in per_mode.items()},
        success_per_mode={
            k: float(np.mean([r["plan_achieved"] for r in v])) if v else float("nan")
            for k, v in per_mode.items()
        },
        mean_episode_length=steps / max(len(results), 1),
    )


__all__ = [
    "NUM_MODES",
    "CollectConfig",
    "CollectSummary",
    "collect_play_dataset",
    "episode_seed",
    "record_episode",
]
