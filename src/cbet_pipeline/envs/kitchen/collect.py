"""Record scripted kitchen play into raw episode folders, on several processes.

Each episode carries out one plan (distinct tasks in an order) drawn from a fixed set of
plans. Plans are built from the combinations of `plan_lengths` tasks out of `tasks` (by
default the 35 four-task combinations of all seven, BeT's kitchen play; the visual kitchen
plays one to four of the paper's five): `heldout_combinations` of them are recorded only into
the validation split (pinned in the episode's metadata), so held-out goals include
combinations the policy never saw done together.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cbet_pipeline.envs.collection import collect_episodes
from cbet_pipeline.envs.kitchen.env import (
    ACTION_NAMES,
    CAMERA_NAMES,
    ENV_ID,
    QPOS_DIMS,
    QVEL_DIMS,
    STATE_NAMES,
    TASKS,
    KitchenConfig,
    KitchenEnv,
)
from cbet_pipeline.envs.kitchen.play_agent import KitchenPlayAgent, PlayAgentConfig
from cbet_pipeline.recording import CameraSpec, EpisodeWriter

SOURCE = "sim:kitchen-scripted-play"
COMBINATIONS = tuple(itertools.combinations(TASKS, 4))  # 35, each in TASKS order: BeT's kitchen play
# Orders a player avoids: the open hinge door stands in front of the sliding door's handle.
BLOCKED_ORDERS = (("hinge cabinet", "slide cabinet"),)


def feasible(tasks: tuple[str, ...]) -> bool:
    """No task comes after one that blocks it (`BLOCKED_ORDERS`)."""
    return not any(a in tasks and b in tasks and tasks.index(a) < tasks.index(b) for a, b in BLOCKED_ORDERS)


def plan_combinations(tasks: tuple[str, ...], lengths: tuple[int, ...]) -> tuple[tuple[str, ...], ...]:
    """Every combination of `lengths` tasks out of `tasks`, each in TASKS order (shortest first)."""
    ordered = tuple(t for t in TASKS if t in tasks)
    return tuple(c for n in sorted(set(lengths)) for c in itertools.combinations(ordered, n))


def feasible_orders(combination: tuple[str, ...]) -> int:
    return sum(feasible(p) for p in itertools.permutations(combination))


def _order(combination: tuple[str, ...], rng: np.random.Generator) -> tuple[str, ...]:
    while True:
        tasks = tuple(combination[i] for i in rng.permutation(len(combination)))
        if feasible(tasks):
            return tasks


@dataclass(frozen=True)
class CollectConfig:
    num_episodes: int = 300
    seed: int = 0
    workers: int = 2
    max_steps: int = 700  # an episode ends when its plan is over, or here
    num_plans: int = 300  # orders of tasks the training split is played from
    tasks: tuple[str, ...] = TASKS  # what play does (in any order)
    plan_lengths: tuple[int, ...] = (4,)  # tasks per episode
    plan_length_weights: tuple[float, ...] | None = (
        None  # how often each length is played; None: equally often
    )
    heldout_combinations: int = 3  # combinations played only into the validation split (one plan each)
    # Plans (tasks in order) recorded into the validation split as fresh sequences, whether or
    # not training plays them too: the visual kitchen's unseen conditionings, the paper's
    # "fresh demonstrations that were not in the training set".
    heldout_plans: tuple[tuple[str, ...], ...] = ()
    # Share of episodes that play a held-out plan, so the held-out goal set keeps its size
    # however many training plans there are (a uniform draw over plans would dilute it).
    heldout_episode_fraction: float = 0.11
    cameras: tuple[
        str, ...
    ] = ()  # state-only by default; the kitchen views "front_left", "front_right" to film
    camera_size: int = 96
    video_crf: int = 0
    # DART-style corrective labels: the env executes the agent's action plus Gaussian noise of
    # this std (action units), the recording keeps the agent's own action; the agent, closed
    # loop, corrects the drift, so the data shows recoveries. 0 records plain play.
    executed_action_noise: float = 0.0
    robot_noise_ratio: float = 0.01  # the env's observation noise (its defaults)
    object_noise_ratio: float = 0.0005
    agent: PlayAgentConfig = field(default_factory=PlayAgentConfig)

    def __post_init__(self) -> None:
        unknown = set(self.cameras) - set(CAMERA_NAMES)
        if unknown:
            raise ValueError(f"unknown kitchen cameras {sorted(unknown)}; available: {CAMERA_NAMES}")
        unknown = [t for t in self.tasks if t not in TASKS]
        if unknown or len(set(self.tasks)) != len(self.tasks) or not self.tasks:
            raise ValueError(f"kitchen play tasks must be distinct tasks of {TASKS}, got {list(self.tasks)}")
        if not self.plan_lengths or not all(1 <= n <= len(self.tasks) for n in self.plan_lengths):
            raise ValueError(
                f"plan_lengths must be in [1, {len(self.tasks)}] (the tasks), got {list(self.plan_lengths)}"
            )
        object.__setattr__(
            self, "heldout_plans", tuple(tuple(p) for p in self.heldout_plans)
        )  # YAML gives lists
        for plan in self.heldout_plans:
            if (
                not plan
                or any(t not in self.tasks for t in plan)
                or len(set(plan)) != len(plan)
                or not feasible(tuple(plan))
            ):
                raise ValueError(
                    f"held-out plan {list(plan)} must be distinct tasks of {list(self.tasks)} in a feasible order"
                )
        weights = self.plan_length_weights
        if weights is not None and (
            len(weights) != len(self.plan_lengths) or min(weights) < 0 or sum(weights) <= 0
        ):
            raise ValueError(
                f"plan_length_weights must be one non-negative weight per plan length, got {weights}"
            )
        combinations = plan_combinations(self.tasks, self.plan_lengths)
        if not 0 <= self.heldout_combinations < len(combinations) or self.num_plans < 1:
            raise ValueError(f"need 0 <= heldout_combinations < {len(combinations)} and num_plans >= 1")
        # distinct training plans there can be, whichever combinations are held out
        orders = sum(
            sorted(feasible_orders(c) for c in combinations)[: len(combinations) - self.heldout_combinations]
        )
        if self.num_plans > orders:
            raise ValueError(
                f"num_plans {self.num_plans} is more than the {orders} distinct orders of these tasks"
            )
        if not 0.0 <= self.heldout_episode_fraction < 1.0:
            raise ValueError(
                f"heldout_episode_fraction must be in [0, 1), got {self.heldout_episode_fraction}"
            )


class ExecutedActionNoise:
    """What the env executes under DART-style noise: the agent's action + N(0, `std`), clipped
    to the action range (the action itself when `std` is 0). The generator is the episode's own
    (`[seed, 4]`), so a noisy episode repeats from its seed."""

    def __init__(self, std: float, seed: int):
        self.std = float(std)
        self.rng = np.random.default_rng([seed, 4])

    def __call__(self, action: np.ndarray) -> np.ndarray:
        if self.std <= 0:
            return action
        return np.clip(action + self.rng.normal(0.0, self.std, action.shape), -1.0, 1.0)


@dataclass(frozen=True)
class Plan:
    tasks: tuple[str, ...]
    heldout: bool  # its combination is recorded only into the validation split


def play_plans(config: CollectConfig) -> tuple[Plan, ...]:
    """The collection's plans, from its seed: training plans cover every task; each held-out
    combination gets one order of its own and never appears in a training plan; no plan has
    a blocked order."""
    rng = np.random.default_rng([config.seed, 7])
    combinations = plan_combinations(config.tasks, config.plan_lengths)
    order = rng.permutation(len(combinations))
    heldout = [combinations[i] for i in order[: config.heldout_combinations]]
    allowed = [combinations[i] for i in order[config.heldout_combinations :]]
    plans: list[Plan] = []
    while len(plans) < config.num_plans:
        tasks = _order(allowed[int(rng.integers(len(allowed)))], rng)
        if all(p.tasks != tasks for p in plans):
            plans.append(Plan(tasks, heldout=False))
        if len(plans) == config.num_plans and not set(config.tasks) <= {t for p in plans for t in p.tasks}:
            plans.pop(int(rng.integers(len(plans))))  # some task is missing: draw again
    plans += [Plan(_order(c, rng), heldout=True) for c in heldout]
    plans += [Plan(tuple(p), heldout=True) for p in config.heldout_plans]
    return tuple(plans)


def draw_plan(plans: tuple[Plan, ...], heldout_episode_fraction: float, seed: int,
              length_weights: dict[int, float] | None = None) -> Plan:  # fmt: skip
    """An episode's plan, from its seed: a held-out plan with probability
    `heldout_episode_fraction` (when there are any), else one of the training plans. Plans of
    several lengths: the training plan's length first (by `length_weights`, else uniformly), so
    that one-task episodes are as common as asked (there are 5 orders of one of five tasks
    against 120 of four); held-out plans are drawn uniformly."""
    rng = np.random.default_rng([seed, 2])
    heldout = [p for p in plans if p.heldout]
    held_out = bool(heldout) and rng.random() < heldout_episode_fraction
    pool = heldout if held_out else [p for p in plans if not p.heldout]
    lengths = sorted({len(p.tasks) for p in pool})
    if len(lengths) > 1 and not held_out:  # held-out plans are a list of their own: each as often
        if length_weights is None:
            length = lengths[int(rng.integers(len(lengths)))]
        else:
            w = np.array([length_weights.get(n, 0.0) for n in lengths], np.float64)
            length = lengths[int(rng.choice(len(lengths), p=w / w.sum()))]
        pool = [p for p in pool if len(p.tasks) == length]
    return pool[int(rng.integers(len(pool)))]


def multi_hot(tasks: list[str] | tuple[str, ...]) -> list[float]:
    """The 7-D label of a set of tasks (BeT's task order), the label-conditioned baseline's goal."""
    return [float(t in tasks) for t in TASKS]


@dataclass
class CollectSummary:
    episodes: int
    steps: int
    wall_s: float
    steps_per_s: float
    plan_completion: float  # fraction of planned tasks completed
    all_tasks_rate: float  # episodes that completed all their planned tasks
    extra_tasks: float  # tasks completed outside the plan, per episode
    task_success: dict[str, float]  # per task: completed when planned
    heldout_episodes: int
    mean_episode_length: float

    def describe(self) -> str:
        return (
            f"collected {self.episodes} kitchen episodes, {self.steps} steps at {self.steps_per_s:.0f} steps/s; "
            f"planned tasks completed {self.plan_completion:.3f}, all planned {self.all_tasks_rate:.3f}"
        )

    def metrics(self) -> dict[str, float]:
        out = {
            "episodes": float(self.episodes), "steps": float(self.steps), "wall_s": self.wall_s,
            "steps_per_s": self.steps_per_s, "plan_completion": self.plan_completion,
            "all_tasks_rate": self.all_tasks_rate, "extra_tasks": self.extra_tasks,
            "heldout_episodes": float(self.heldout_episodes), "mean_episode_length": self.mean_episode_length,
        }  # fmt: skip
        out.update({f"{t.replace(' ', '_')}_success": v for t, v in self.task_success.items()})
        return out


def record_episode(env: KitchenEnv, episode_dir: Path, seed: int, plan: Plan, config: CollectConfig) -> dict:
    """Play one plan with the scripted agent and write it; returns its outcome."""
    agent = KitchenPlayAgent(env, np.random.default_rng([seed, 1]), plan.tasks, config.agent)
    state, info = env.reset(seed=seed)
    agent.reset()
    cameras = [
        CameraSpec(c, config.camera_size, config.camera_size, crf=config.video_crf) for c in config.cameras
    ]
    fps = 1.0 / env.dt
    writer = EpisodeWriter(
        episode_dir, env_id=ENV_ID, fps=fps, seed=seed, cameras=cameras, state_names=list(STATE_NAMES),
        action_names=list(ACTION_NAMES), source=SOURCE,
        extra={
            "plan": list(plan.tasks),
            "heldout_combination": plan.heldout,
            "executed_action_noise": config.executed_action_noise,
            "state_layout": {"policy_observation": [0, 30], "qpos": [QPOS_DIMS[0], QPOS_DIMS[-1] + 1],
                             "qvel": [QVEL_DIMS[0], QVEL_DIMS[-1] + 1]},
            "env_kwargs": {"max_episode_steps": config.max_steps, "robot_noise_ratio": config.robot_noise_ratio,
                           "object_noise_ratio": config.object_noise_ratio},
            **({"split": "validation"} if plan.heldout else {}),
        },
    )  # fmt: skip
    executed = ExecutedActionNoise(config.executed_action_noise, seed)
    with writer:
        step = 0
        while True:
            frames = env.render_cameras() if cameras else {}
            action = agent.act(state[:9])
            writer.add_step(step / fps, state, action, frames)
            if agent.done or step >= config.max_steps - 1:
                break
            state, _, _, _, info = env.step(executed(action))
            step += 1
        completed = list(info["completed"])
        outcome = {
            "num_steps": step + 1,
            "score": float(len(set(plan.tasks) & set(completed))),
            "tasks_completed": completed,
            "extra_tasks": [t for t in completed if t not in plan.tasks],
            "attempts": agent.outcome()["attempts"],
        }
        writer.close(extra={
            "outcome": outcome,
            "tasks_attempted": [a["task"] for a in outcome["attempts"]],
            "tasks_completed": completed,
            "label": multi_hot(completed),
        })  # fmt: skip
    return {"plan": plan, **outcome}


# ---------------------------------------------------------------- parallel collection
def _make_env(config: CollectConfig) -> KitchenEnv:
    env_config = KitchenConfig(config.max_steps, config.robot_noise_ratio, config.object_noise_ratio)
    return KitchenEnv(env_config, camera_size=config.camera_size, cameras=config.cameras)


def record_play_episode(env: KitchenEnv, episode_dir: Path, seed: int, config: CollectConfig) -> dict:
    """One episode of the collection: its plan drawn from the episode's seed, then recorded."""
    weights = (
        None
        if config.plan_length_weights is None
        else dict(zip(config.plan_lengths, config.plan_length_weights))
    )
    plan = draw_plan(play_plans(config), config.heldout_episode_fraction, seed, weights)
    return record_episode(env, episode_dir, seed, plan, config)


def collect_play_dataset(out_dir: str | Path, config: CollectConfig) -> CollectSummary:
    """Write `config.num_episodes` episodes into `out_dir` using `config.workers` processes."""
    results, wall = collect_episodes(out_dir, config, _make_env, record_play_episode, desc="collect kitchen")
    return summarize(results, wall)


def summarize(results: list[dict], wall_s: float) -> CollectSummary:
    steps = sum(r["num_steps"] for r in results)
    planned = [(t, t in r["tasks_completed"]) for r in results for t in r["plan"].tasks]
    return CollectSummary(
        episodes=len(results),
        steps=steps,
        wall_s=wall_s,
        steps_per_s=steps / wall_s if wall_s > 0 else float("nan"),
        plan_completion=float(np.mean([done for _, done in planned])) if planned else float("nan"),
        all_tasks_rate=float(np.mean([r["score"] == len(r["plan"].tasks) for r in results]))
        if results
        else float("nan"),
        extra_tasks=float(np.mean([len(r["extra_tasks"]) for r in results])) if results else float("nan"),
        task_success={
            t: float(np.mean([d for u, d in planned if u == t]))
            if any(u == t for u, _ in planned)
            else float("nan")
            for t in TASKS
        },  # fmt: skip
        heldout_episodes=sum(r["plan"].heldout for r in results),
        mean_episode_length=steps / max(len(results), 1),
    )


_replay_env: KitchenEnv | None = None


def scripted_play(metadata: dict, seed: int, max_steps: int) -> np.ndarray:
    """States [T, 89] of the scripted agent playing a recorded episode's plan again from the
    env's reset (with its own `seed`): the agent's score on a goal is the policy's ceiling."""
    global _replay_env
    if _replay_env is None:
        _replay_env = KitchenEnv(KitchenConfig(max_episode_steps=max_steps))
    env = _replay_env
    plan = tuple(metadata.get("extra", {}).get("plan", ()))
    agent = KitchenPlayAgent(env, np.random.default_rng([seed, 3]), plan)
    state, _ = env.reset(seed=seed)
    agent.reset()
    states = [state]
    for _ in range(max_steps):
        if agent.done:
            break
        state, *_ = env.step(agent.act(state[:9]))
        states.append(state)
    return np.stack(states)
