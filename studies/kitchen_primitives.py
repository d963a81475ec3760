"""How reliably each scripted kitchen primitive completes its task, with the play noise on:
`python -m studies.kitchen_primitives --tries 20`.

Each task is tried `tries` times (seeds 0..tries-1) from the env's reset pose and as many
times from the state left after two other tasks (`BEFORE`), by the play agent with its default
configuration (jitter, speed, hesitations, give-ups and one retry). Prints one row per task
with both success counts and the strategies drawn; the tests assert the same numbers.
"""

from __future__ import annotations

import argparse
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from cbet_pipeline.envs.kitchen.collect import ExecutedActionNoise
from cbet_pipeline.envs.kitchen.env import TASKS, KitchenEnv
from cbet_pipeline.envs.kitchen.play_agent import KitchenPlayAgent, PlayAgentConfig
from cbet_pipeline.processes import spawn_context

# Where a primitive is tried from besides the reset pose: the state left after two other tasks
# (never a blocked order of `collect.BLOCKED_ORDERS`: the plans avoid those).
BEFORE = {
    "bottom burner": ("microwave", "slide cabinet"), "top burner": ("kettle", "hinge cabinet"),
    "light switch": ("top burner", "microwave"), "slide cabinet": ("microwave", "light switch"),
    "hinge cabinet": ("kettle", "bottom burner"), "microwave": ("light switch", "top burner"),
    "kettle": ("slide cabinet", "bottom burner"),
}  # fmt: skip


@dataclass
class PrimitiveReliability:
    task: str
    tries: int
    from_reset: int
    after_others: int
    strategies: dict[str, int]
    steps: float  # mean steps per try


def play(env: KitchenEnv, plan: tuple[str, ...], seed: int, max_steps: int = 600,
         executed_action_noise: float = 0.0) -> KitchenPlayAgent:  # fmt: skip
    """The play agent (default configuration: noise on) playing `plan` from the env's current
    state; the env executes its action + N(0, `executed_action_noise`), as `collect` does."""
    agent = KitchenPlayAgent(env, np.random.default_rng([seed, 1]), plan, PlayAgentConfig())
    agent.reset()
    executed = ExecutedActionNoise(executed_action_noise, seed)
    state = env._state()
    for _ in range(max_steps):
        if agent.done:
            break
        state, *_ = env.step(executed(agent.act(state[:9])))
    return agent


def primitive_reliability(
    task: str, tries: int = 20, executed_action_noise: float = 0.0
) -> PrimitiveReliability:
    env = KitchenEnv()
    try:
        env.reset(seed=12345)
        play(env, BEFORE[task], seed=12345)
        if not all(t in env.completed for t in BEFORE[task]):
            raise RuntimeError(f"the agent did not set up the state for {task!r}: {env.completed}")
        after = env.data.qpos.copy(), env.data.qvel.copy()
        from_reset = after_others = 0
        strategies: Counter[str] = Counter()
        steps = []
        for seed in range(tries):
            for start in ("reset", "after"):
                options = {"qpos": after[0], "qvel": after[1]} if start == "after" else None
                env.reset(seed=seed, options=options)
                agent = play(env, (task,), seed, executed_action_noise=executed_action_noise)
                done = task in env.completed
                from_reset += done and start == "reset"
                after_others += done and start == "after"
                strategies.update(a.strategy for a in agent.attempts)
                steps.append(sum(a.steps for a in agent.attempts))
        return PrimitiveReliability(
            task, tries, from_reset, after_others, dict(strategies), float(np.mean(steps))
        )
    finally:
        env.close()


def all_primitives(tries: int = 20, workers: int = 2, executed_action_noise: float = 0.0,
                   tasks: tuple[str, ...] = TASKS) -> list[PrimitiveReliability]:  # fmt: skip
    with ProcessPoolExecutor(workers, mp_context=spawn_context()) as pool:
        n = len(tasks)
        return list(pool.map(primitive_reliability, tasks, [tries] * n, [executed_action_noise] * n))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--tries", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--executed-action-noise",
        type=float,
        default=0.0,
        help="the env executes the agent's action + N(0, this), as collect's DART-style noise",
    )
    args = parser.parse_args(argv)
    print("| task | from reset | after two other tasks | strategies drawn (attempts) | mean steps |")
    print("|---|---|---|---|---|")
    for r in all_primitives(args.tries, args.workers, args.executed_action_noise):
        drawn = ", ".join(f"{k} {v}" for k, v in sorted(r.strategies.items()))
        print(
            f"| {r.task} | {r.from_reset}/{r.tries} | {r.after_others}/{r.tries} | {drawn} | {r.steps:.0f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
