"""The fork road as a Gymnasium env on highway-env: a car reaches one goal area by either of two routes.

The paper's CARLA experiment rebuilt in 2-D (docs/fork.md): the ego car is highway-env's
kinematic bicycle `Vehicle` under `ContinuousAction` ([acceleration, steering] in [-1, 1]),
with no other traffic. The observation is the true state (`STATE_NAMES`), recorded for
replay and scoring; a visual policy sees only the ego-centred top-down camera `topdown`.
An episode ends when the car reaches the goal area, leaves the road or crashes, or at the
time limit.
"""

from __future__ import annotations

import os

# pygame needs a video driver even to draw offscreen; "dummy" makes highway-env skip drawing
# altogether (blank frames), so the default here is SDL's "offscreen" driver.
os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
# SDL's own SIGINT/SIGTERM handlers turn the signal into a quit event nobody reads: a pool
# worker holding a camera then ignores its pool's SIGTERM and the collect stage hangs at exit.
os.environ.setdefault("SDL_NO_SIGNAL_HANDLERS", "1")

from dataclasses import dataclass, field  # noqa: E402

import numpy as np  # noqa: E402
import pygame  # noqa: E402
from gymnasium import spaces  # noqa: E402
from highway_env.envs.common.abstract import AbstractEnv  # noqa: E402
from highway_env.envs.common.action import action_factory  # noqa: E402
from highway_env.envs.common.graphics import EnvViewer  # noqa: E402
from highway_env.envs.common.observation import ObservationType  # noqa: E402
from highway_env.road.graphics import LaneGraphics, RoadGraphics, RoadObjectGraphics  # noqa: E402
from highway_env.road.lane import AbstractLane  # noqa: E402
from highway_env.road.road import Road  # noqa: E402

from cbet_pipeline.envs.fork.road import (  # noqa: E402
    BRANCH_NODES,
    LEFT,
    RIGHT,
    ForkGeometry,
    make_markers,
    make_network,
)

ENV_ID = "cbet_pipeline/ForkRoad-v0"  # registered with Gymnasium by this package
CAMERA_NAMES = ("topdown",)
STATE_NAMES = (
    "x", "y", "heading", "speed",
    "on_left", "on_right", "in_goal_area", "off_road",  # 0/1 flags of where the car is now
    "progress", "lateral",  # x over the road's length; signed offset from the closest lane's centre
)  # fmt: skip
X, Y, HEADING, SPEED, ON_LEFT, ON_RIGHT, IN_GOAL, OFF_ROAD, PROGRESS, LATERAL = range(len(STATE_NAMES))
ACTION_NAMES = ("acceleration", "steering")
EGO_COLOR = (230, 60, 60)  # red, unlike both branches' markers (highway-env draws an uncontrolled car yellow)
GRASS, ASPHALT = (80, 130, 70), (70, 70, 70)


@dataclass(frozen=True)
class ForkRoadConfig:
    """Timing, start distribution and camera; the road itself is `geometry`."""

    geometry: ForkGeometry = field(default_factory=ForkGeometry)
    control_hz: float = 10.0  # one kinematic step per action
    max_episode_steps: int = 350
    start_x: tuple[float, float] = (2.0, 12.0)
    start_y: float = 0.5  # uniform in +-
    start_heading: float = 0.03  # rad, uniform in +-
    start_speed: tuple[float, float] = (8.0, 12.0)
    acceleration_range: tuple[float, float] = (-5.0, 5.0)  # m/s^2 at action -1 / +1 (highway-env's)
    steering_range: tuple[float, float] = (-np.pi / 4, np.pi / 4)
    view_metres: float = 40.0  # the camera's field of view, at any pixel size
    centering: tuple[float, float] = (0.3, 0.5)  # the car sits at 30% of the width: the view looks ahead


GROUND_SPACING = 2.0  # metres between the road outline's points (highway-env's 5 cuts the curves' corners)


def lane_outline(lane: AbstractLane, spacing: float = GROUND_SPACING) -> np.ndarray:
    """The lane's surface as a closed polygon in world coordinates [N, 2]: one edge out, the other back."""
    s = np.append(np.arange(0.0, lane.length, spacing), lane.length)
    half = lane.width_at(0) / 2
    left = [lane.position(si, -half) for si in s]
    right = [lane.position(si, half) for si in reversed(s)]
    return np.asarray(left + right, dtype=np.float64)


class ForkViewer(EnvViewer):
    """highway-env's offscreen viewer with the road's surface filled in: asphalt on grass.

    highway-env draws a road as lane lines on a uniform grey; a filled road gives a camera a
    large-area cue to where the road runs relative to the car, which lane keeping from a
    pooled image embedding needs. The rest is highway-env's own drawing, in its order.

    Two things are done here rather than by highway-env's `LaneGraphics.draw_ground` and
    `RoadGraphics.display_road_objects`, for speed (they took 77% of a frame): the road's outline
    is computed once per lane, not re-walked along the lane every frame, and markers out of view
    are not drawn."""

    def display(self) -> None:
        if not self.enabled:
            return
        surface, road = self.sim_surface, self.env.road
        surface.move_display_window_to(self.window_position())
        surface.fill(GRASS)
        centre, reach = self.window_position(), self.env.fork.view_metres  # lanes out of view are not drawn
        visible = [
            (lane, outline) for lane, outline in self.env.ground_outlines if lane.distance(centre) < reach
        ]
        origin = np.asarray(surface.origin, dtype=np.float64)
        for _, outline in visible:
            # the truncation of highway-env's WorldSurface.pos2pix, for the whole outline at once
            pixels = ((outline - origin) * surface.scaling).astype(int)
            pygame.draw.polygon(surface, ASPHALT, pixels.tolist(), 0)
        for lane, _ in visible:
            LaneGraphics.display(lane, surface)
        for obj in road.objects:
            if abs(obj.position[0] - centre[0]) < reach and abs(obj.position[1] - centre[1]) < reach:
                RoadObjectGraphics.display(obj, surface, offscreen=self.offscreen)
        RoadGraphics.display_traffic(road, surface, simulation_frequency=self.env.config["simulation_frequency"],
                                     offscreen=self.offscreen)  # fmt: skip


class ForkStateObservation(ObservationType):
    """The env's true state vector, instead of highway-env's Kinematics table (pandas, and slow)."""

    def space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(len(STATE_NAMES),), dtype=np.float32)

    def observe(self) -> np.ndarray:
        self.env.last_state = self.env.state()  # reward, termination and info read it: computed once a step
        return self.env.last_state


class ForkRoadEnv(AbstractEnv):
    """highway-env's `AbstractEnv` with the fork road, one ego car and a state observation."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = "rgb_array", camera_size: int = 96,
                 cameras: tuple[str, ...] = CAMERA_NAMES, config: ForkRoadConfig | None = None):  # fmt: skip
        if os.environ.get("SDL_VIDEODRIVER") == "dummy":
            raise RuntimeError(
                "SDL_VIDEODRIVER=dummy makes highway-env draw nothing: unset it (or use 'offscreen')"
            )
        unknown = set(cameras) - set(CAMERA_NAMES)
        if unknown:
            raise ValueError(f"unknown cameras {sorted(unknown)}; available: {CAMERA_NAMES}")
        self.cameras = tuple(cameras)
        self.fork = config or ForkRoadConfig()
        self.camera_size = int(camera_size)
        self._geometry = self.fork.geometry
        self._network = make_network(self._geometry)
        self._branch_lanes = tuple(
            [lane for (a, b), lanes in self._lanes() if a in nodes or b in nodes for lane in lanes]
            for nodes in BRANCH_NODES
        )
        self._all_lanes = [lane for _, lanes in self._lanes() for lane in lanes]
        # the camera's road surface
        self.ground_outlines = [(lane, lane_outline(lane)) for lane in self._all_lanes]
        self._end_lane = self._network.get_lane(("rejoin", "end", 0))
        self._start_options: dict | None = None
        self.last_state = np.zeros(len(STATE_NAMES), np.float32)  # the state the last observation returned
        hz = int(self.fork.control_hz)
        super().__init__(
            config={
                "action": {"type": "ContinuousAction", "acceleration_range": self.fork.acceleration_range,
                           "steering_range": self.fork.steering_range},
                "simulation_frequency": hz,
                "policy_frequency": hz,
                "screen_width": self.camera_size,
                "screen_height": self.camera_size,
                "scaling": self.camera_size / self.fork.view_metres,
                "centering_position": list(self.fork.centering),
                "offscreen_rendering": True,
            },
            render_mode=render_mode,
        )  # fmt: skip

    def _lanes(self):
        return [((a, b), lanes) for a, to in self._network.graph.items() for b, lanes in to.items()]

    # ------------------------------------------------------------------- scene
    def define_spaces(self) -> None:
        self.observation_type = ForkStateObservation(self)
        self.action_type = action_factory(self, self.config["action"])
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A random start from `seed`; `options={"state": s}` starts from a recorded state's x, y,
        heading and speed instead (the rest of the state follows from the position)."""
        self._start_options = options
        return super().reset(seed=seed, options=None)

    def _reset(self) -> None:
        c, rng = self.fork, self.np_random
        self.road = Road(network=self._network, np_random=rng, record_history=False)
        self.road.objects = make_markers(self.road, self._geometry)
        x = rng.uniform(*c.start_x)
        y = rng.uniform(-c.start_y, c.start_y)
        heading = rng.uniform(-c.start_heading, c.start_heading)
        speed = rng.uniform(*c.start_speed)
        if self._start_options and "state" in self._start_options:
            state = np.asarray(self._start_options["state"], dtype=np.float64).reshape(-1)
            if state.shape != (len(STATE_NAMES),) or not np.isfinite(state).all():
                raise ValueError(f"reset state must be {len(STATE_NAMES)} finite numbers, got {state.shape}")
            x, y, heading, speed = state[[X, Y, HEADING, SPEED]]
        vehicle = self.action_type.vehicle_class(self.road, np.array([x, y], dtype=np.float64), float(heading),
                                                 float(speed))  # fmt: skip
        vehicle.color = EGO_COLOR
        self.road.vehicles.append(vehicle)
        self.vehicle = vehicle

    # ------------------------------------------------------------------- state
    def state(self) -> np.ndarray:
        """The true state (`STATE_NAMES`) of the ego car, float32."""
        g, v = self._geometry, self.vehicle
        p = v.position
        on_branch = [any(lane.on_lane(p) for lane in lanes) for lanes in self._branch_lanes]
        on_left, on_right = on_branch[LEFT] and not on_branch[RIGHT], on_branch[RIGHT] and not on_branch[LEFT]
        on_road = any(lane.on_lane(p, margin=g.off_road_margin) for lane in self._all_lanes)
        in_goal = self._end_lane.on_lane(p) and p[0] >= g.goal_x
        lateral = v.lane.local_coordinates(p)[1] if v.lane is not None else 0.0
        return np.array(
            [p[0], p[1], v.heading, v.speed, on_left, on_right, in_goal, not on_road,
             np.clip(p[0] / g.end_x, 0.0, 1.0), lateral],
            dtype=np.float32,
        )  # fmt: skip

    def _reward(self, action) -> float:
        return float(self.last_state[IN_GOAL])

    def _is_terminated(self) -> bool:
        s = self.last_state
        return bool(s[IN_GOAL] or s[OFF_ROAD] or self.vehicle.crashed)

    def _is_truncated(self) -> bool:
        return self.time * self.fork.control_hz >= self.fork.max_episode_steps - 1e-6

    def _info(self, obs, action=None) -> dict:
        s = self.last_state
        return {"speed": float(s[SPEED]), "crashed": bool(self.vehicle.crashed), "success": bool(s[IN_GOAL])}

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        return super().step(action)

    # --------------------------------------------------------------- rendering
    def render_camera(self, camera: str = "topdown") -> np.ndarray:
        """The ego-centred top-down frame, uint8 [H, W, 3]."""
        if camera not in CAMERA_NAMES:
            raise ValueError(f"unknown camera {camera!r}; available: {CAMERA_NAMES}")
        if self.viewer is None:
            self.viewer = ForkViewer(self)
        frame = self.render()
        assert frame is not None
        return np.ascontiguousarray(frame)

    def render_cameras(self) -> dict[str, np.ndarray]:
        return {name: self.render_camera(name) for name in self.cameras}

    def close(self) -> None:
        # highway-env's viewer calls pygame.quit(), which is process-wide: it would pull the display out
        # from under the other envs of a rollout worker. Drop this env's viewer and leave pygame running.
        self.done = True
        self.viewer = None

    def metres_per_pixel(self, camera: str = "topdown") -> float:
        return self.fork.view_metres / self.camera_size
