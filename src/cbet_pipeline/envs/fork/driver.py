"""A scripted driver for the fork road: follow the lane centres of one route, like a person would.

Steering and speed come from highway-env's own `ControlledVehicle.steering_control` and
`speed_control` (a lane-following pursuit controller), run on a shadow vehicle that mirrors the
ego car and is never put on the road. Human-like variation: a target speed drawn per episode
that drifts slowly, and a slowly drifting lateral offset from the lane centre (both
Ornstein-Uhlenbeck), plus a little action noise. The route is chosen per episode by the
caller: with two equally long branches, highway-env's `plan_route_to` would always pick one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.vehicle.controller import ControlledVehicle

from cbet_pipeline.envs.fork.env import ForkRoadEnv
from cbet_pipeline.envs.fork.road import ROUTE_LANES, route_lanes


@dataclass(frozen=True)
class DriverConfig:
    speed_range: tuple[float, float] = (9.0, 13.0)  # m/s, the episode's mean target speed
    speed_drift_std: float = 1.0  # m/s, stationary std of the target speed's drift
    lateral_offset_std: float = 0.5  # m, stationary std of the offset from the lane centre
    lateral_offset_limit: float = 1.0  # m
    drift_time: float = 3.0  # s, correlation time of both drifts
    action_noise_std: float = 0.03  # in action units
    # As a driver may keep to the side of the exit it will take: over the last `approach_length`
    # metres before the fork the car moves `approach_offset` towards its branch's side, and
    # back over the first `approach_length` / 2 metres after it. Off by default: with it, a
    # policy that sees 1 s of its own drift reads the route off that instead of off its goal.
    approach_offset: float = 0.0  # m
    approach_length: float = 25.0  # m


class _Drift:
    """An Ornstein-Uhlenbeck process sampled every `dt` seconds with stationary std `std`."""

    def __init__(self, rng: np.random.Generator, std: float, tau: float, dt: float):
        self.rng, self.decay = rng, float(np.exp(-dt / tau))
        self.scale = std * np.sqrt(1 - self.decay**2)
        self.value = float(rng.normal(0.0, std))

    def step(self) -> float:
        self.value = self.decay * self.value + self.scale * float(self.rng.normal())
        return self.value


class ScriptedDriver:
    """Drives `route` (0 left, 1 right) of a `ForkRoadEnv`; `act(env)` gives the next action in [-1, 1]."""

    def __init__(
        self, env: ForkRoadEnv, route: int, rng: np.random.Generator, config: DriverConfig | None = None
    ):
        self.config = config or DriverConfig()
        c, dt = self.config, 1.0 / env.fork.control_hz
        self.route = int(route)
        self.rng = rng
        self.lanes = route_lanes(env.road.network, self.route)
        self.lane_keys = [(a, b, 0) for a, b in ROUTE_LANES[self.route]]
        self.segment = 0
        self.mean_speed = float(rng.uniform(*c.speed_range))
        self.speed_drift = _Drift(rng, c.speed_drift_std, c.drift_time, dt)
        self.offset_drift = _Drift(rng, c.lateral_offset_std, c.drift_time, dt)
        v = env.vehicle
        self._shadow = ControlledVehicle(env.road, v.position.copy(), v.heading, v.speed)  # never on the road
        self._fork_x = env.fork.geometry.fork_x
        self._acceleration_range = env.fork.acceleration_range
        self._steering_range = env.fork.steering_range

    def act(self, env: ForkRoadEnv) -> np.ndarray:
        c, v = self.config, env.vehicle
        # move on to the route's next lane once past the end of this one
        while self.segment < len(self.lanes) - 1 and self.lanes[self.segment].local_coordinates(v.position)[0] \
                >= self.lanes[self.segment].length:  # fmt: skip
            self.segment += 1
        lane = self.lanes[self.segment]
        offset = float(np.clip(self.offset_drift.step(), -c.lateral_offset_limit, c.lateral_offset_limit))
        offset += _approach_bias_of(float(v.position[0]), self._fork_x, self.route, c)
        s, _ = lane.local_coordinates(v.position)
        normal = lane.position(s, 1.0) - lane.position(s, 0.0)
        # the controller steers the shadow to the lane centre; shifting the shadow by -offset
        # steers the real car to `offset` from it
        sh = self._shadow
        sh.position, sh.heading, sh.speed = v.position - offset * normal, v.heading, v.speed
        steering = sh.steering_control(self.lane_keys[self.segment])
        target_speed = self.mean_speed + self.speed_drift.step()
        acceleration = sh.speed_control(target_speed)
        action = np.array(
            [_to_unit(acceleration, self._acceleration_range), _to_unit(steering, self._steering_range)]
        )
        action += self.rng.normal(0.0, c.action_noise_std, size=2)
        return np.clip(action, -1.0, 1.0).astype(np.float32)


def _approach_bias_of(x: float, fork_x: float, route: int, config: DriverConfig) -> float:
    """The lateral offset towards the route's side around the fork (lateral is positive to the right)."""
    if config.approach_length <= 0:
        return 0.0
    ramp_in = np.clip((x - (fork_x - config.approach_length)) / config.approach_length, 0.0, 1.0)
    ramp_out = np.clip(1.0 - (x - fork_x) / (config.approach_length / 2), 0.0, 1.0)
    side = -1.0 if route == 0 else 1.0
    return float(side * config.approach_offset * (ramp_in if x < fork_x else ramp_out))


def _to_unit(value: float, value_range: tuple[float, float]) -> float:
    low, high = value_range
    return float(np.clip(2 * (value - low) / (high - low) - 1, -1.0, 1.0))
