"""A scripted play agent for block push: multimodal, and imperfect on purpose.

Each episode picks one of four modes, (which block first) x (which block goes to which
target), then pushes the blocks one after the other: approach a point behind the block on
the block-to-target line, steering around blocks, push along the line while correcting
sideways drift, back off when the block is in. Play-like imperfection comes from action
noise, short hesitations, re-approaches when the block slips off the pusher (and sometimes
on a whim), and attempts that fail and are kept in the data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cbet_pipeline.envs.blockpush.scene import BLOCK_HALF_SIZE, PUSHER_RADIUS

MODE_NAMES = (
    "block0_first/block0->target0",
    "block0_first/block0->target1",
    "block1_first/block0->target0",
    "block1_first/block0->target1",
)
NUM_MODES = len(MODE_NAMES)


def mode_plan(mode: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The mode's two pushes in order, each as (block, target)."""
    first_block = mode // 2
    crossed = mode % 2
    target_of = (crossed, 1 - crossed)  # target of block0, block1
    order = (first_block, 1 - first_block)
    return tuple((b, target_of[b]) for b in order)  # type: ignore[return-value]


def mode_of(order: tuple[int, int], block_target: tuple[int, int]) -> int:
    """Inverse of `mode_plan`: the mode id from the push order and block0's target."""
    return 2 * order[0] + int(block_target[0] == 1)


@dataclass(frozen=True)
class PlayAgentConfig:
    max_speed: float = 0.025  # metres per step while travelling
    push_speed: float = 0.018  # metres per step while pushing
    action_noise_std: float = 0.002
    hesitation_prob: float = 0.015  # per step: start a pause
    hesitation_steps: tuple[int, int] = (2, 6)
    whim_reapproach_prob: float = 0.006  # per pushing step: back off and approach again
    placed_tolerance: float = 0.02  # a block is "in" when this close to the target centre
    approach_clearance: float = 0.075  # keep this far from block centres while travelling
    lateral_gain: float = 0.6
    max_push_steps: int = 120  # per push, then the attempt is abandoned
    give_up_prob: float = 0.03  # per push: abandon it part-way, as a distracted player would
    max_action: float = 0.03


@dataclass
class PushAttempt:
    block: int
    target: int
    completed: bool = False  # the agent saw the block reach its target
    abandoned: bool = False
    steps: int = 0
    reapproaches: int = 0
    give_up_after: int | None = None  # pushing steps before a deliberate give-up
    push_steps: int = 0


@dataclass
class _State:
    plan: tuple[tuple[int, int], ...]
    push_index: int = 0
    phase: str = "approach"  # approach | align | push | retreat | done
    hesitate: int = 0
    retreat: int = 0
    attempts: list[PushAttempt] = field(default_factory=list)


class ScriptedPlayAgent:
    """Acts from the 16-D state observation; one instance plays one episode at a time."""

    def __init__(self, rng: np.random.Generator, config: PlayAgentConfig | None = None):
        self.rng = rng
        self.config = config or PlayAgentConfig()
        self.mode = -1
        self._s: _State | None = None

    def reset(self, mode: int | None = None) -> int:
        """Start an episode in `mode` (drawn uniformly when None); returns the mode."""
        self.mode = int(self.rng.integers(NUM_MODES)) if mode is None else int(mode)
        plan = mode_plan(self.mode)
        self._s = _State(plan=plan, attempts=[self._new_attempt(*plan[0])])
        return self.mode

    def _new_attempt(self, block: int, target: int) -> PushAttempt:
        give_up = None
        if self.rng.random() < self.config.give_up_prob:
            give_up = int(self.rng.integers(3, 25))
        return PushAttempt(block, target, give_up_after=give_up)

    def outcome(self, obs: np.ndarray, radius: float = 0.05) -> list[dict]:
        """Each attempted push with whether its block ends the episode in its target."""
        from cbet_pipeline.envs.blockpush.env import blocks_in_targets

        final = blocks_in_targets(obs, radius)
        return [
            {
                "block": a.block,
                "target": a.target,
                "in_target": bool(final[a.block] == a.target),
                "abandoned": a.abandoned,
                "steps": a.steps,
                "reapproaches": a.reapproaches,
            }
            for a in self.attempts
        ]

    @property
    def attempts(self) -> list[PushAttempt]:
        return [] if self._s is None else list(self._s.attempts)

    @property
    def done(self) -> bool:
        return self._s is not None and self._s.phase == "done"

    # ------------------------------------------------------------------ acting
    def act(self, obs: np.ndarray) -> np.ndarray:
        s, c = self._s, self.config
        if s is None:
            raise RuntimeError("call reset() before act()")
        if s.phase == "done":
            return self._noisy(np.zeros(2))
        if s.hesitate > 0:
            s.hesitate -= 1
            return self._noisy(np.zeros(2))
        if self.rng.random() < c.hesitation_prob:
            s.hesitate = int(self.rng.integers(*c.hesitation_steps))

        attempt = s.attempts[-1]
        attempt.steps += 1
        block, target = s.plan[s.push_index]
        effector = obs[6:8].astype(np.float64)
        # Command relative to the pusher's position target so tracking lag does not build up.
        commanded = obs[8:10].astype(np.float64)
        block_xy = obs[3 * block : 3 * block + 2].astype(np.float64)
        target_xy = obs[10 + 3 * target : 12 + 3 * target].astype(np.float64)
        to_target = target_xy - block_xy
        dist = float(np.linalg.norm(to_target))

        if s.phase != "retreat" and dist < c.placed_tolerance:
            attempt.completed = True
            s.phase, s.retreat = "retreat", 4
        gave_up = attempt.give_up_after is not None and attempt.push_steps >= attempt.give_up_after
        if s.phase != "retreat" and (attempt.steps > c.max_push_steps or gave_up):
            attempt.abandoned = True  # the failure stays in the data
            s.phase, s.retreat = "retreat", 4

        if s.phase == "retreat":
            s.retreat -= 1
            away = effector - block_xy
            away = away / (np.linalg.norm(away) + 1e-9)
            if s.retreat <= 0:
                self._next_push()
            return self._noisy(self._clip(away * c.max_speed * 0.6))

        direction = to_target / (dist + 1e-9)
        contact = block_xy - (BLOCK_HALF_SIZE + PUSHER_RADIUS + 0.004) * direction
        rel = effector - block_xy
        along = float(rel @ direction)
        lateral_vec = rel - along * direction
        lateral = float(np.linalg.norm(lateral_vec))

        if s.phase == "push":
            slipped = lateral > 0.02 or along > -(BLOCK_HALF_SIZE + PUSHER_RADIUS) + 0.005
            if slipped or self.rng.random() < c.whim_reapproach_prob:
                s.phase = "approach"
                attempt.reapproaches += 1
            else:
                attempt.push_steps += 1
                speed = min(c.push_speed, 0.6 * dist + 0.004)
                step = speed * direction - c.lateral_gain * lateral_vec
                aim = effector + step
                return self._noisy(self._clip(aim - commanded))

        # approach: reach a staging point behind the block, then align onto the contact point.
        if s.phase == "align" and (lateral > 0.03 or along > -0.035):
            s.phase = "approach"
        if s.phase == "approach":
            staging = block_xy - 0.1 * direction
            velocity = self._steer(effector, staging, obs, c.max_speed)
            if np.linalg.norm(effector - staging) < 0.012:
                s.phase = "align"
        else:
            to_contact = contact - effector
            d = float(np.linalg.norm(to_contact))
            velocity = to_contact * min(1.0, c.max_speed * 0.7 / (d + 1e-9))
            if d < 0.008:
                s.phase = "push"
        return self._noisy(self._clip(effector + velocity - commanded))

    # ----------------------------------------------------------------- helpers
    def _steer(self, effector, goal, obs, speed) -> np.ndarray:
        """Velocity toward `goal` that slides around blocks closer than the clearance."""
        c = self.config
        to_goal = goal - effector
        dist = float(np.linalg.norm(to_goal))
        velocity = to_goal * min(1.0, speed / (dist + 1e-9))
        for b in range(2):
            rel = effector - obs[3 * b : 3 * b + 2]
            d = float(np.linalg.norm(rel))
            goal_is_here = float(np.linalg.norm(goal - obs[3 * b : 3 * b + 2])) < c.approach_clearance
            if d < c.approach_clearance and not goal_is_here:
                push_out = rel / (d + 1e-9)
                # keep the tangential part of the motion, add an outward push
                velocity = velocity - min(0.0, float(velocity @ push_out)) * push_out
                velocity = velocity + push_out * speed * (c.approach_clearance - d) / c.approach_clearance
            elif (
                goal_is_here and d < c.approach_clearance and float(rel @ (goal - obs[3 * b : 3 * b + 2])) < 0
            ):
                # goal is behind this block but we are in front of it: circle around
                push_out = rel / (d + 1e-9)
                tangent = np.array([-push_out[1], push_out[0]])
                if float(tangent @ to_goal) < 0:
                    tangent = -tangent
                velocity = tangent * speed + push_out * speed * max(0.0, 0.07 - d) / 0.07
        n = float(np.linalg.norm(velocity))
        return velocity if n <= speed else velocity * (speed / n)

    def _next_push(self) -> None:
        s = self._s
        assert s is not None
        if s.push_index + 1 >= len(s.plan):
            s.phase = "done"
            return
        s.push_index += 1
        s.phase = "approach"
        s.attempts.append(self._new_attempt(*s.plan[s.push_index]))

    def _clip(self, action: np.ndarray) -> np.ndarray:
        m = self.config.max_action
        return np.clip(action, -m, m)

    def _noisy(self, action: np.ndarray) -> np.ndarray:
        noise = self.rng.normal(0.0, self.config.action_noise_std, size=2)
        return self._clip(action + noise).astype(np.float32)
