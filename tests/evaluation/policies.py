"""Real (scripted) policies behind the evaluation's RolloutPolicy protocol, for the evaluation tests.

One `ScriptedPlayAgent` per env slot. The goal-steering policy reads where the goal's blocks
ended, picks the mode whose assignment matches and retries the plan while the blocks are not
there yet; the random-mode policy ignores the goal, as an unconditional play policy would.
"""

from __future__ import annotations

import numpy as np

from cbet_pipeline.envs.blockpush.env import blocks_in_targets
from cbet_pipeline.envs.blockpush.play_agent import ScriptedPlayAgent, mode_of


class GoalSteeringPolicy:
    """Pushes each block to the target it occupies in the goal's last frame."""

    conditioning = "goal"
    label_dim = 0
    cameras: tuple[str, ...] = ()

    def __init__(self, goal_length: int = 3, seed: int = 0, retry: bool = True):
        self.goal_length = goal_length
        self.retry = retry
        self._seed = seed
        self.agents: list[ScriptedPlayAgent] = []
        self.modes: np.ndarray = np.zeros(0, dtype=np.int64)

    def seed(self, seed: int) -> None:
        self._seed = seed

    def reset(self, num_envs: int = 1) -> None:
        # One generator per slot, so slot i's actions do not depend on how envs are batched.
        self.agents = [ScriptedPlayAgent(np.random.default_rng([self._seed, i])) for i in range(num_envs)]
        self.modes = np.full(num_envs, -1, dtype=np.int64)

    def _mode_for(self, i: int, goal: np.ndarray | None) -> int | None:
        if goal is None:
            return None
        target = blocks_in_targets(goal[-1])
        first = int(self.agents[i].rng.integers(2))  # the goal's assignment fixes the score, not the order
        return mode_of((first, 1 - first), (int(target[0]), int(target[1])))

    def act_batch(
        self, observations: np.ndarray, goals: np.ndarray | None = None, labels=None, images=None, active=None
    ) -> np.ndarray:
        if len(observations) != len(self.agents):
            raise ValueError(f"reset(num_envs={len(observations)}) first")
        actions = np.zeros((len(observations), 2), dtype=np.float32)
        for i, (agent, obs) in enumerate(zip(self.agents, observations, strict=True)):
            goal = None if goals is None else goals[i]
            if self.modes[i] < 0:
                self.modes[i] = agent.reset(self._mode_for(i, goal))
            elif agent.done and self.retry and goal is not None:
                want = blocks_in_targets(goal[-1])
                if (blocks_in_targets(obs) != want).any():
                    agent.reset(int(self.modes[i]))  # blocks not where the goal has them: go again
            actions[i] = agent.act(obs)
        return actions


class RandomModePolicy(GoalSteeringPolicy):
    """Unconditional: each slot plays a uniformly drawn mode whatever the goal."""

    def __init__(self, goal_length: int = 3, seed: int = 0):
        super().__init__(goal_length, seed, retry=False)

    def _mode_for(self, i: int, goal: np.ndarray | None) -> int | None:
        return None
