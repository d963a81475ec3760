"""Franka Kitchen: gymnasium-robotics' `FrankaKitchen-v1`, wrapped for play recording and evaluation.

The physics, the task checks and the observation noise are the upstream env's; this wrapper
only flattens what it returns and keeps everything a recording needs to replay exactly.

State layout (89 floats, `STATE_NAMES`):
    [0:30]   what the policy sees: the env's noisy robot joint positions (9) and object joint
             positions (21), BeT's relay-kitchen layout (`OBS_DIMS`)
    [30:60]  the true joint positions `qpos` (robot 9 + objects 21), noise free (`QPOS_DIMS`)
    [60:89]  the true joint velocities `qvel` (robot 9 + objects 20) (`QVEL_DIMS`)
Task completion is read from the true positions, as the env does (`task_completion`).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import gymnasium_robotics
import numpy as np

from cbet_pipeline.envs.rendering import mujoco, shared_small_frame_renderer

gym.register_envs(gymnasium_robotics)

ENV_ID = "FrankaKitchen-v1"
# Views of the whole kitchen for image policies, as MuJoCo free cameras (look-at point, distance
# in m, azimuth and elevation in degrees), since the scene's own two cameras (`left_cap`,
# `right_cap`) look at the counter beside the robot: neither sees the hinge cabinet (the
# paper's oven door) open, and `right_cap` not the microwave. From the front left and the
# front right, both show the robot, the burners, the kettle, the microwave and the hinge
# cabinet, like the paper's two cameras facing its toy kitchen (tests/envs/test_kitchen.py
# counts the pixels each task changes in each camera).
KITCHEN_VIEWS = {
    "front_left": ((-0.4, 0.6, 2.05), 2.3, 65.0, -22.0),
    "front_right": ((-0.3, 0.6, 2.05), 2.3, 115.0, -22.0),
}
SCENE_CAMERAS = ("left_cap", "right_cap")
# Geom groups drawn. The Panda's visual meshes have 133,740 faces (the rest of the kitchen
# about 6,500), so policy frames draw its collision meshes (group 3) instead: 50.6 against
# 30.2 frames/s from `front_left` at 96 px on one core. Videos people watch draw the visual
# meshes, which the env moves from group 0 (the floor's) to group 2.
POLICY_FRAME_GROUPS = (0, 1, 3)
VIDEO_FRAME_GROUPS = (0, 1, 2)
CAMERA_NAMES = tuple(KITCHEN_VIEWS) + SCENE_CAMERAS
# BeT's one-hot goal order of the seven tasks.
TASKS = (
    "bottom burner",
    "top burner",
    "light switch",
    "slide cabinet",
    "hinge cabinet",
    "microwave",
    "kettle",
)
TASK_QPOS = {  # the env's OBS_ELEMENT_INDICES: joints of qpos whose distance to the goal decides a task
    "bottom burner": (11, 12), "top burner": (15, 16), "light switch": (17, 18), "slide cabinet": (19,),
    "hinge cabinet": (20, 21), "microwave": (22,), "kettle": (23, 24, 25, 26, 27, 28, 29),
}  # fmt: skip
TASK_GOALS = {  # the env's OBS_ELEMENT_GOALS (its docstring is wrong on several: trust these)
    "bottom burner": (-0.88, -0.01), "top burner": (-0.92, -0.01), "light switch": (-0.69, -0.05),
    "slide cabinet": (0.37,), "hinge cabinet": (0.0, 1.45), "microwave": (-0.75,),
    "kettle": (-0.23, 0.75, 1.62, 0.99, 0.0, 0.0, -0.06),
}  # fmt: skip
COMPLETION_THRESHOLD = 0.3  # the env's BONUS_THRESH
UNMOVED_JOINT = 0.03  # a task's joint whose goal is this close to its start is not one the task moves

ROBOT_JOINTS = (*(f"panda_joint{i}" for i in range(1, 8)), "finger_right", "finger_left")
OBJECT_QPOS = (
    "knob1", "bottom_right_burner", "knob2", "bottom_left_burner", "knob3", "top_right_burner", "knob4",
    "top_left_burner", "light_switch", "light_joint", "slide_cabinet", "left_hinge_cabinet",
    "right_hinge_cabinet", "microwave", "kettle_x", "kettle_y", "kettle_z", "kettle_qw", "kettle_qx",
    "kettle_qy", "kettle_qz",
)  # fmt: skip
OBJECT_QVEL = (
    *OBJECT_QPOS[:14],
    "kettle_vx",
    "kettle_vy",
    "kettle_vz",
    "kettle_wx",
    "kettle_wy",
    "kettle_wz",
)
QPOS_NAMES = (*ROBOT_JOINTS, *OBJECT_QPOS)
STATE_NAMES = (
    *(f"obs_{n}" for n in QPOS_NAMES),
    *(f"qpos_{n}" for n in QPOS_NAMES),
    *(f"qvel_{n}" for n in (*ROBOT_JOINTS, *OBJECT_QVEL)),
)
ACTION_NAMES = tuple(f"{n}_velocity" for n in ROBOT_JOINTS)
OBS_DIMS = tuple(range(0, 30))
QPOS_DIMS = tuple(range(30, 60))
QVEL_DIMS = tuple(range(60, 89))
STATE_DIM = len(STATE_NAMES)
NQ, NV = 30, 29


def kitchen_camera(name: str) -> str | mujoco.MjvCamera:
    """What `mujoco.Renderer.update_scene` takes for camera `name`: the scene's own by name, a
    kitchen view as a free camera."""
    if name in SCENE_CAMERAS:
        return name
    if name not in KITCHEN_VIEWS:
        raise ValueError(f"unknown kitchen camera {name!r}; available: {CAMERA_NAMES}")
    lookat, distance, azimuth, elevation = KITCHEN_VIEWS[name]
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = lookat
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    return camera


def scene_option(groups: tuple[int, ...]) -> mujoco.MjvOption:
    """Drawing options that show only the geom `groups` (POLICY_FRAME_GROUPS, VIDEO_FRAME_GROUPS)."""
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[list(groups)] = 1
    return option


def _move_robot_visual_meshes_to_group_2(model: mujoco.MjModel) -> None:
    robot_body = np.array(
        [
            (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "").startswith("panda0_")
            for b in model.geom_bodyid
        ]
    )
    visual = (model.geom_group == 0) & (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH) & robot_body
    model.geom_group[visual] = 2  # drawing only: contacts are set by contype/conaffinity, not groups


def task_completion(states: np.ndarray) -> np.ndarray:
    """[..., 7] int: 1 where a task's true joints lie within the env's threshold of its goal."""
    states = np.asarray(states)
    if states.shape[-1] != STATE_DIM:
        raise ValueError(f"kitchen states have {STATE_DIM} dims, got shape {states.shape}")
    qpos = states[..., QPOS_DIMS[0] : QPOS_DIMS[-1] + 1]
    done = [
        np.linalg.norm(qpos[..., list(TASK_QPOS[t])] - np.asarray(TASK_GOALS[t]), axis=-1)
        < COMPLETION_THRESHOLD
        for t in TASKS
    ]
    return np.stack(done, axis=-1).astype(np.int64)


def goal_state_of_tasks(completed: np.ndarray, start: np.ndarray) -> np.ndarray:
    """[N, 89] states with each asked task (`completed` [N, 7] > 0) done: the joints it moves at
    the env's goal for them, in the observation and the true qpos alike; everything else (the
    arm, the tasks not asked for) as in `start` [N, 89]. A task's joint whose goal lies within
    `UNMOVED_JOINT` of where it starts stays there: play never moves it (the hinge cabinet's left
    door, the kettle's tilt), and its exact goal value, a few of the data's standard deviations
    off, took a policy's held-out score by outcome from 3.0 to 1.4 on goals with that task."""
    completed, states = np.asarray(completed) > 0, np.array(start, dtype=np.float32, copy=True)
    if states.shape[-1] != STATE_DIM or completed.shape != (len(states), len(TASKS)):
        raise ValueError(f"need completed [N, {len(TASKS)}] and start [N, {STATE_DIM}], got "
                         f"{completed.shape} and {states.shape}")  # fmt: skip
    for t, task in enumerate(TASKS):
        joints = np.asarray(TASK_QPOS[task])
        goal = np.broadcast_to(np.asarray(TASK_GOALS[task], dtype=np.float32), (len(states), len(joints)))
        moved = completed[:, t, None] & (np.abs(goal - states[:, QPOS_DIMS[0] + joints]) > UNMOVED_JOINT)
        for dims in (joints, QPOS_DIMS[0] + joints):  # the observation's copy of qpos, then qpos
            part = states[:, dims]
            states[:, dims] = np.where(moved, goal, part)
    return states


# Objects the paper puts into its kitchen at evaluation only (its Figure 1, bottom rows), in
# view of both kitchen views and off the tasks' objects: (position, geom type, size, colour).
# Drawn only: no contacts, no joints, so the physics and the 89-D state are the scene's own.
DISTRACTORS = (
    ((0.3, 0.35, 1.66), mujoco.mjtGeom.mjGEOM_BOX, (0.05, 0.05, 0.05), (0.9, 0.1, 0.1, 1.0)),
    ((-1.05, 0.2, 1.66), mujoco.mjtGeom.mjGEOM_BOX, (0.04, 0.06, 0.05), (0.9, 0.8, 0.1, 1.0)),
    ((-0.55, 0.25, 1.66), mujoco.mjtGeom.mjGEOM_SPHERE, (0.05, 0.0, 0.0), (0.1, 0.8, 0.1, 1.0)),
    ((0.15, 0.6, 1.67), mujoco.mjtGeom.mjGEOM_CYLINDER, (0.04, 0.07, 0.0), (0.1, 0.2, 0.9, 1.0)),
)


@dataclass(frozen=True)
class KitchenConfig:
    max_episode_steps: int = 280  # the env's default
    robot_noise_ratio: float = 0.01  # the env's defaults: the noise the policy sees
    object_noise_ratio: float = 0.0005
    distractors: int = 0  # the first this many of DISTRACTORS in the scene

    def __post_init__(self) -> None:
        if not 0 <= self.distractors <= len(DISTRACTORS):
            raise ValueError(f"distractors must be in [0, {len(DISTRACTORS)}], got {self.distractors}")


def scene_with_distractors(xml_path: str, count: int) -> mujoco.MjModel:
    """The kitchen's model compiled from its XML with the first `count` DISTRACTORS added to the
    world (bodies after the scene's own, so every existing id, qpos and qvel stays where it was)."""
    spec = mujoco.MjSpec.from_file(xml_path)
    for i, (pos, geom_type, size, rgba) in enumerate(DISTRACTORS[:count]):
        body = spec.worldbody.add_body(name=f"distractor{i}", pos=pos)
        body.add_geom(type=geom_type, size=size, rgba=rgba, contype=0, conaffinity=0, group=1)
    return spec.compile()


class KitchenEnv:
    """`FrankaKitchen-v1` with flat 89-D states, all seven tasks tracked, and resets to recorded states.

    `step` returns `(state, reward, terminated, truncated, info)`; `info["completed"]` is the
    list of tasks completed so far in order (a copy: the env reuses its own;
    `task_completion(state)` gives this step's flags). Episodes never terminate on completion
    (play goes on); they are truncated at `max_episode_steps`.
    """

    def __init__(
        self, config: KitchenConfig | None = None, camera_size: int = 96, cameras: tuple[str, ...] = ()
    ):
        self.config = config or KitchenConfig()
        unknown = set(cameras) - set(CAMERA_NAMES)
        if unknown:
            raise ValueError(f"unknown cameras {sorted(unknown)}; available: {CAMERA_NAMES}")
        self.env = gym.make(
            ENV_ID,
            tasks_to_complete=list(TASKS),
            terminate_on_tasks_completed=False,
            remove_task_when_completed=True,
            max_episode_steps=self.config.max_episode_steps,
            robot_noise_ratio=self.config.robot_noise_ratio,
            object_noise_ratio=self.config.object_noise_ratio,
            disable_env_checker=True,  # it warns that the env reuses its goal dict, which this wrapper copies
        )
        self.kitchen = self.env.unwrapped
        if self.config.distractors:
            self._swap_model(scene_with_distractors(self.kitchen.robot_env.fullpath, self.config.distractors))
        self.model: mujoco.MjModel = self.kitchen.model
        _move_robot_visual_meshes_to_group_2(self.model)
        self.data: mujoco.MjData = self.kitchen.data
        self.cameras = tuple(cameras)
        self.camera_size = int(camera_size)
        self._renderer: mujoco.Renderer | None = None
        self._policy_frame_option = scene_option(POLICY_FRAME_GROUPS)
        self._observation = np.zeros(30)
        self._completed: list[str] = []
        self.dt = float(self.kitchen.robot_env.dt)

    def _swap_model(self, model: mujoco.MjModel) -> None:
        """Run the env on `model` (the scene plus drawn-only bodies): gymnasium-robotics builds its
        model from a fixed XML path, so the compiled one replaces it in the robot env and the
        kitchen env, which both step it; the env's own viewer, never used here, keeps the old."""
        if model.nq != NQ or model.nv != NV or model.nu != self.kitchen.model.nu:
            raise ValueError(f"a kitchen scene must keep its {NQ} qpos, {NV} qvel and actuators")
        data = mujoco.MjData(model)
        for env in (self.kitchen.robot_env, self.kitchen):
            env.model, env.data = model, data

    @property
    def position_bounds(self) -> np.ndarray:
        """[9, 2] the env's clip of the robot's actuator targets."""
        return np.asarray(self.kitchen.robot_env.robot_pos_bound[:9], np.float64).copy()

    @property
    def completed(self) -> list[str]:
        return list(self._completed)

    def _state(self) -> np.ndarray:
        return np.concatenate([self._observation, self.data.qpos, self.data.qvel]).astype(np.float32)

    def _info(self) -> dict:
        return {"completed": list(self._completed)}

    def _remember(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        self._observation = np.concatenate([obs[0:9], obs[18:39]])  # noisy robot qpos, object qpos
        return self._state()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """The env's fixed reset pose; `seed` sets its observation noise. `options` may hold
        `qpos` [30] and `qvel` [29]: start from that recorded state instead."""
        obs, _ = self.env.reset(seed=seed)
        self._completed = []
        state = self._remember(obs["observation"])
        if options and "qpos" in options:
            state = self.set_state(np.asarray(options["qpos"]), np.asarray(options.get("qvel", np.zeros(NV))))
        return state, self._info()

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Put the simulator in a recorded state; the next action is taken relative to it."""
        if qpos.shape != (NQ,) or qvel.shape != (NV,):
            raise ValueError(
                f"a kitchen state is qpos [{NQ}] and qvel [{NV}], got {qpos.shape} and {qvel.shape}"
            )
        robot = self.kitchen.robot_env
        robot.set_state(qpos, qvel)
        robot_obs = robot._get_obs()  # refreshes the noisy joint positions the next action is relative to
        self._completed = [t for t, done in zip(TASKS, task_completion(self._state())) if done]
        self.kitchen.tasks_to_complete = set(TASKS) - set(self._completed)
        return self._remember(self.kitchen._get_obs(robot_obs)["observation"])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.asarray(action, dtype=np.float64).reshape(9)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        obs, reward, _, truncated, info = self.env.step(action)
        for task in info["step_task_completions"]:
            if task not in self._completed:
                self._completed.append(task)
        return self._remember(obs["observation"]), float(reward), False, bool(truncated), self._info()

    # ------------------------------------------------------------- rendering
    def _ensure_renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            # one per process for the scene: each env's data is drawn through it
            scene = ("FrankaKitchen-v1", self.config.distractors)
            self._renderer = shared_small_frame_renderer(
                self.model, self.camera_size, self.camera_size, scene
            )
        return self._renderer

    def render_camera(self, camera: str) -> np.ndarray:
        """One camera's RGB image, uint8 [H, W, 3]: a kitchen view or one of the scene's cameras."""
        renderer = self._ensure_renderer()
        renderer.update_scene(
            self.data, camera=kitchen_camera(camera), scene_option=self._policy_frame_option
        )
        return renderer.render()

    def render_cameras(self) -> dict[str, np.ndarray]:
        return {name: self.render_camera(name) for name in self.cameras}

    def close(self) -> None:
        self._renderer = None  # the process's shared renderer outlives the env
        self.env.close()
