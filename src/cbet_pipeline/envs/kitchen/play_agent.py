"""A scripted play agent for the seven kitchen tasks, imperfect on purpose.

Each primitive is a generator of `Command`s (end-effector position, orientation,
finger width, speed) for `ArmController`, reading the simulator's true state: where the
handles are now, how far its object joint has moved. A primitive watches its own task's
joints and stops before overshooting; a failed attempt backs off and is retried. Play-like
variety comes from the strategy drawn per task (grasp or push, two grasps of a door), the
jitter of every waypoint, the speed of each episode, short hesitations and occasional
give-ups, all from the episode's random generator.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from cbet_pipeline.envs.kitchen.control import (
    FINGER_CLOSED,
    FINGER_OPEN,
    ArmController,
    rotation_about,
    rotation_error,
)
from cbet_pipeline.envs.kitchen.env import TASK_GOALS, TASKS, KitchenEnv, task_completion
from cbet_pipeline.envs.rendering import mujoco


@dataclass(frozen=True)
class Command:
    """One step's target: an end-effector pose (position, rotation [3, 3]) or, when `joints` is
    set, an arm posture [7]; the finger width; the speed, a fraction of the controller's."""

    position: np.ndarray
    rotation: np.ndarray
    finger: float
    speed: float = 1.0
    joints: np.ndarray | None = None


Z = np.array([0.0, 0.0, 1.0])
X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class PlayAgentConfig:
    jitter: float = 0.008  # metres of uniform waypoint jitter, per axis
    speed_range: tuple[float, float] = (0.7, 1.0)  # of the controller's speeds, drawn per episode
    hesitation_prob: float = 0.01  # per step: pause for a few steps
    hesitation_steps: tuple[int, int] = (2, 6)
    retries: int = 1  # further attempts after a failed one
    give_up_prob: float = 0.03  # per task: abandon it part-way, as a distracted player would
    reach_tolerance: float = 0.012  # metres: a waypoint is reached this close
    waypoint_steps: int = 45  # at most, per waypoint


@dataclass
class TaskAttempt:
    task: str
    strategy: str
    completed: bool = False
    abandoned: bool = False
    steps: int = 0


class Scene:
    """What primitives read and command: the arm's pose, sites, task joints, the episode's randomness.

    `home_*` are the arm at the env's (fixed) reset posture, wherever the episode started:
    the gripper pointing +y into the kitchen, its fingers closing along x."""

    def __init__(self, env: KitchenEnv, controller: ArmController, rng: np.random.Generator,
                 config: PlayAgentConfig, speed: float):  # fmt: skip
        self.env, self.controller, self.rng, self.config, self.speed = env, controller, rng, config, speed
        reset = mujoco.MjData(env.model)
        reset.qpos[:] = env.kitchen.robot_env.init_qpos
        mujoco.mj_forward(env.model, reset)
        self.home_joints = reset.qpos[:7].copy()
        self.home_position = reset.site_xpos[controller.site].copy()
        self.home_rotation = reset.site_xmat[controller.site].reshape(3, 3).copy()

    def site(self, name: str) -> np.ndarray:
        return self.env.data.site(name).xpos.copy()

    def joint(self, qpos_index: int) -> float:
        return float(self.env.data.qpos[qpos_index])

    def done(self, task: str) -> bool:
        state = np.concatenate([np.zeros(30), self.env.data.qpos, self.env.data.qvel])
        return bool(task_completion(state)[TASKS.index(task)])

    def jitter(self, scale: float = 1.0) -> np.ndarray:
        return self.rng.uniform(-1, 1, 3) * self.config.jitter * scale

    @property
    def position(self) -> np.ndarray:
        return self.controller.position

    def move(self, position: np.ndarray, rotation: np.ndarray, finger: float, speed: float = 1.0,
             tolerance: float | None = None, steps: int | None = None, turn_tolerance: float = 0.15,
             ) -> Iterator[Command]:  # fmt: skip
        """Command one waypoint until the effector is within `tolerance` metres and
        `turn_tolerance` radians of it, or `steps` pass."""
        tolerance = self.config.reach_tolerance if tolerance is None else tolerance
        best, since_best = np.inf, 0
        for _ in range(steps or self.config.waypoint_steps):
            yield Command(position, rotation, finger, speed * self.speed)
            distance = float(np.linalg.norm(self.position - position))
            turn = float(np.linalg.norm(rotation_error(self.controller.rotation, rotation)))
            if distance < tolerance and turn < turn_tolerance:
                return
            progress = distance + 0.1 * turn
            best, since_best = (progress, 0) if progress < best - 0.002 else (best, since_best + 1)
            if since_best >= 6:  # blocked (a handle, a panel): stop pushing into it
                return

    def hold(self, steps: int, finger: float | None = None) -> Iterator[Command]:
        position, rotation = self.position, self.controller.rotation
        width = float(np.mean(self.env.data.qpos[7:9])) if finger is None else finger
        for _ in range(steps):
            yield Command(position, rotation, width, self.speed)

    def push(self, direction: np.ndarray, rotation: np.ndarray, finger: float, reached: Callable[[], bool],
             lead: float = 0.03, steps: int = 80) -> Iterator[Command]:  # fmt: skip
        """Drive the effector along `direction`, `lead` metres ahead of where it is, until `reached()`."""
        direction = np.asarray(direction, np.float64) / np.linalg.norm(direction)
        for _ in range(steps):
            if reached():
                return
            yield Command(self.position + lead * direction, rotation, finger, self.speed)

    def arc(self, anchor: np.ndarray, axis: np.ndarray, rotation: np.ndarray, finger: float,
            angle_now: Callable[[], float], reached: Callable[[], bool], rate: float, steps: int,
            follow: float = 0.0, max_lead: float = 0.15, slipped: Callable[[], bool] | None = None,
            ) -> Iterator[Command]:  # fmt: skip
        """Carry a gripped handle around a hinge: the grip point turns by `rate` per step about
        `axis` through `anchor`, never more than `max_lead` ahead of the door's measured angle.
        The hand turns `follow` x as much (0: it keeps its orientation, which holds a bar best).
        Stops early once `slipped()`: the handle has left the fingers, and the attempt is retried."""
        radius = self.position - anchor
        start = angle_now()
        turned = 0.0
        for _ in range(steps):
            if reached() or (slipped is not None and slipped()):
                return
            door = angle_now() - start
            turned = door + float(np.clip(turned + rate - door, -max_lead, max_lead))
            yield Command(
                anchor + rotation_about(axis, turned) @ radius,
                rotation_about(axis, turned * follow) @ rotation,
                finger,
                self.speed,
            )


# ---------------------------------------------------------------------- the seven primitives
def _approach(scene: Scene, point: np.ndarray, rotation: np.ndarray, finger: float,
              back: np.ndarray = -0.12 * Y) -> Iterator[Command]:  # fmt: skip
    """Come in to `point` from `back` of it (a pre-grasp pose first), fingers set on the way;
    the last few centimetres slowly, so the object is not bumped away."""
    yield from scene.move(point + back, rotation, finger, tolerance=0.03)
    yield from scene.move(point, rotation, finger, speed=0.5)


def _release(scene: Scene, back: np.ndarray = -0.12 * Y) -> Iterator[Command]:
    """Open the fingers and back away (toward the robot, -y, unless told otherwise)."""
    yield from scene.hold(3, FINGER_OPEN)
    yield from scene.move(
        scene.position + back, scene.controller.rotation, FINGER_OPEN, tolerance=0.03, steps=20
    )


def slide_cabinet(scene: Scene, strategy: str) -> Iterator[Command]:
    """Open the sliding door along +x: push the handle's left side ("push"), or grasp it and pull ("grasp")."""
    rot = scene.home_rotation
    target = TASK_GOALS["slide cabinet"][0] + scene.rng.uniform(-0.03, 0.03)
    handle = scene.site("slide_site")
    if strategy == "push":
        yield from _approach(scene, handle + np.array([-0.07, 0.0, 0.0]) + scene.jitter(), rot, FINGER_CLOSED)
    else:
        yield from _approach(scene, handle + scene.jitter(0.5), rot, FINGER_OPEN)
        yield from scene.hold(4, FINGER_CLOSED)
    yield from scene.push(np.array([1.0, 0, 0]), rot, FINGER_CLOSED, lambda: scene.joint(19) >= target)
    yield from _release(scene)


def light_switch(scene: Scene, strategy: str) -> Iterator[Command]:
    """Flip the light switch's lever toward -x, from its +x side, at its tip ("tip") or nearer the pivot ("near")."""
    rot = scene.home_rotation
    lever = scene.site("light_site")
    offset = np.array([0.06, 0.0, 0.0]) if strategy == "tip" else np.array([0.05, 0.02, 0.0])
    yield from _approach(scene, lever + offset + scene.jitter(), rot, FINGER_CLOSED)
    target = TASK_GOALS["light switch"][0] + 0.05
    yield from scene.push(np.array([-1.0, -0.3, 0]), rot, FINGER_CLOSED, lambda: scene.joint(17) <= target)
    yield from _release(scene)


def _burner(scene: Scene, task: str, strategy: str) -> Iterator[Command]:
    """Grasp a burner knob from the front and turn it with the wrist until the burner reads on."""
    site, joint = ("knob2_site", 11) if task == "bottom burner" else ("knob4_site", 15)
    knob = scene.site(site)
    rot = scene.home_rotation
    yield from _approach(scene, knob + np.array([0, 0.005, 0]) + scene.jitter(0.5), rot, FINGER_OPEN)
    yield from scene.hold(5, FINGER_CLOSED)
    goal = TASK_GOALS[task][0] + scene.rng.uniform(-0.05, 0.05)
    grip = scene.position
    turned = 0.0
    for _ in range(60):
        remaining = scene.joint(joint) - goal  # the knob turns toward negative angles
        if remaining <= 0.06:  # stop a little early: the knob coasts on
            break
        turned = min(turned + float(np.clip(0.6 * remaining, 0.02, 0.08)), 1.6)
        yield Command(grip, rotation_about(Y, turned) @ rot, FINGER_CLOSED, scene.speed)
    yield from _release(scene)


def bottom_burner(scene: Scene, strategy: str) -> Iterator[Command]:
    yield from _burner(scene, "bottom burner", strategy)


def top_burner(scene: Scene, strategy: str) -> Iterator[Command]:
    yield from _burner(scene, "top burner", strategy)


def _door(scene: Scene, handle_site: str, joint: int, opening: float, goal: float, strategy: str, rate: float,
          follow: float = 0.0, steps: int = 90, max_lead: float = 0.15) -> Iterator[Command]:  # fmt: skip
    """Grasp a door's vertical handle bar (at its middle, or `GRIP_HEIGHT` above or below it: the
    strategy) and carry it around the hinge until the door is open to `goal`."""
    model, data = scene.env.model, scene.env.data
    anchor = data.xanchor[model.jnt_qposadr.tolist().index(joint)].copy()
    rot = scene.home_rotation
    handle = scene.site(handle_site) + GRIP_HEIGHT[strategy] * Z
    yield from _approach(scene, handle + scene.jitter(0.5), rot, FINGER_OPEN)
    yield from scene.hold(5, FINGER_CLOSED)
    grip = scene.position - scene.site(handle_site)  # the hand, from the handle, once grasped
    yield from scene.arc(
        anchor,
        Z,
        rot,
        FINGER_CLOSED,
        lambda: scene.joint(joint),
        lambda: opening * (scene.joint(joint) - goal) >= 0,
        opening * rate,
        steps,
        follow,
        max_lead,
        lambda: bool(np.linalg.norm(scene.position - scene.site(handle_site) - grip) > SLIP),
    )
    yield from _release(scene, back=-0.06 * Y)


GRIP_HEIGHT = {"middle": 0.0, "upper": 0.06, "lower": -0.06}  # metres along a door's handle bar
SLIP = 0.05  # metres the hand may drift from where it grasped a handle before the grip counts as lost


def microwave(scene: Scene, strategy: str) -> Iterator[Command]:
    goal = TASK_GOALS["microwave"][0] + scene.rng.uniform(-0.08, 0.05)
    yield from _door(scene, "microhandle_site", 22, -1.0, goal, strategy, rate=0.025)


def hinge_cabinet(scene: Scene, strategy: str) -> Iterator[Command]:
    goal = TASK_GOALS["hinge cabinet"][1] + scene.rng.uniform(-0.1, 0.05)
    yield from _door(scene, "hinge_site2", 21, 1.0, goal, strategy, rate=0.04, steps=120)


def kettle(scene: Scene, strategy: str) -> Iterator[Command]:
    """Grasp the kettle's handle from above and behind, lift it, carry it onto the back-left
    burner and set it down. The hand is tilted forward (45 or 30 degrees: the strategy), so the
    wrist stays clear of the knob panel that overhangs the back burners."""
    tilt = {"tilted": np.radians(45), "level": np.radians(30)}[strategy] + scene.rng.uniform(-0.05, 0.05)
    pitch = rotation_about(X, -tilt)
    approach = pitch @ Y  # forward and down
    # fingers across the bar
    grip_rotation = rotation_about(approach, np.pi / 2) @ pitch @ scene.home_rotation
    handle = scene.site("kettle_site")
    yield from _approach(scene, handle + scene.jitter(0.5), grip_rotation, FINGER_OPEN, back=-0.12 * approach)
    yield from scene.hold(6, FINGER_CLOSED)
    offset = scene.position - scene.env.data.qpos[23:26]  # the grip, from the kettle's origin
    lift = np.array([0, 0, 0.08])
    carry = 0.6  # of the usual speed: a kettle swung fast slips in the fingers
    yield from scene.move(scene.position + lift, grip_rotation, FINGER_CLOSED, carry, tolerance=0.02)
    place = np.asarray(TASK_GOALS["kettle"][:3]) + offset + scene.jitter()
    yield from scene.move(place + lift, grip_rotation, FINGER_CLOSED, carry, tolerance=0.02, steps=60)
    yield from scene.move(place + np.array([0, 0, 0.01]), grip_rotation, FINGER_CLOSED, carry, tolerance=0.01)
    yield from _release(scene, back=-0.10 * approach)


PRIMITIVES: dict[str, tuple[Callable[[Scene, str], Iterator[Command]], tuple[str, ...]]] = {
    "bottom burner": (bottom_burner, ("front",)),
    "top burner": (top_burner, ("front",)),
    "light switch": (light_switch, ("tip", "near")),
    "slide cabinet": (slide_cabinet, ("push", "grasp")),
    "hinge cabinet": (hinge_cabinet, ("middle", "lower")),
    "microwave": (microwave, ("middle", "upper")),
    "kettle": (kettle, ("tilted", "level")),
}


class KitchenPlayAgent:
    """Plays one episode: a plan of tasks in order, each by a drawn strategy, retried when it fails.

    `act(observation)` returns the next [9] action; `done` turns True once the plan is over
    (the episode then ends). Everything random comes from `rng`, so an episode repeats from its seed.
    """

    def __init__(self, env: KitchenEnv, rng: np.random.Generator, plan: tuple[str, ...],
                 config: PlayAgentConfig | None = None):  # fmt: skip
        unknown = set(plan) - set(TASKS)
        if unknown:
            raise ValueError(f"unknown kitchen tasks {sorted(unknown)}; known: {TASKS}")
        self.env, self.rng, self.plan = env, rng, tuple(plan)
        self.config = config or PlayAgentConfig()
        self.controller = ArmController(env.model, env.data, env.dt, env.position_bounds)
        self.attempts: list[TaskAttempt] = []
        self.done = False
        self._commands: Iterator[Command] | None = None
        self._pause = 0
        self._last: Command | None = None

    def reset(self) -> None:
        """Call after the env's reset (or after putting it in a recorded state)."""
        self.controller.reset()
        low, high = self.config.speed_range
        self.scene = Scene(
            self.env, self.controller, self.rng, self.config, float(self.rng.uniform(low, high))
        )
        # the null-space pull: toward the reset posture, from any start
        self.controller.rest = self.scene.home_joints
        self.attempts, self.done, self._pause = [], False, 0
        self._commands = self._play()

    def act(self, observation: np.ndarray) -> np.ndarray:
        assert self._commands is not None, "reset the agent first"
        c = self.config
        if self._pause == 0 and self._last is not None and self.rng.random() < c.hesitation_prob:
            self._pause = int(self.rng.integers(c.hesitation_steps[0], c.hesitation_steps[1] + 1))
        if self._pause > 0 and self._last is not None:
            self._pause -= 1
            command = self._last
        else:
            command = next(self._commands, None)
            if command is None:
                self.done = True
                command = Command(self.controller.position, self.controller.rotation,
                                  float(np.mean(self.env.data.qpos[7:9])), self.scene.speed)  # fmt: skip
            self._last = command
        if command.joints is not None:
            action = self.controller.joint_action(observation, command.joints, command.finger, command.speed)
        else:
            action = self.controller.action(observation, command.position, command.rotation, command.finger,
                                            command.speed)  # fmt: skip
        return action.astype(np.float32)

    def _play(self) -> Iterator[Command]:
        c, scene = self.config, self.scene
        for task in self.plan:
            primitive, strategies = PRIMITIVES[task]
            for _ in range(1 + c.retries):
                if scene.done(task):
                    break
                attempt = TaskAttempt(task, str(self.rng.choice(strategies)))
                self.attempts.append(attempt)
                give_up = int(self.rng.integers(15, 60)) if self.rng.random() < c.give_up_prob else None
                for command in primitive(scene, attempt.strategy):
                    attempt.steps += 1
                    if give_up is not None and attempt.steps >= give_up:
                        attempt.abandoned = True
                        break
                    yield command
                yield from scene.hold(3, FINGER_OPEN)
                attempt.completed = scene.done(task)
                if attempt.completed:
                    break
                yield from _release(scene)
            yield from _go_home(scene)

    def outcome(self) -> dict:
        """The episode's tasks: planned, attempted (with strategies) and completed, in order."""
        return {
            "plan": list(self.plan),
            "attempts": [dataclasses.asdict(a) for a in self.attempts],
        }


def _go_home(scene: Scene) -> Iterator[Command]:
    """Back to the reset posture between tasks (jittered), fingers open, in joint space: it
    unwinds whatever arm configuration the last task left, so every primitive starts alike."""
    posture = scene.home_joints + scene.rng.uniform(-0.05, 0.05, 7)
    for _ in range(40):
        yield Command(scene.position, scene.home_rotation, FINGER_OPEN, scene.speed, joints=posture)
        if np.abs(scene.env.data.qpos[:7] - posture).max() < 0.05:
            return
