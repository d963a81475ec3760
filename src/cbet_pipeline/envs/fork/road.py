"""The fork road: one start segment, two branches that look different, one shared goal area.

Geometry (metres, x along the road; highway-env draws y downwards, so the *left* branch, as a
driver heading +x sees it, lies at negative y):

    start ──► fork ─┬─ left: taper out, straight, taper back (yellow obstacles, solid borders) ─┬─► end ─► goal area
                    └─ right: the mirror image (blue landmarks, dashed borders) ───────────────┘

Both branches have the same length, so a breadth-first route planner (`plan_route_to`) would
always pick the same one; the scripted driver chooses its route itself (`ROUTE_LANES`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, LineType, SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.objects import Landmark, Obstacle, RoadObject

ROUTE_NAMES = ("left", "right")
LEFT, RIGHT = 0, 1


@dataclass(frozen=True)
class ForkGeometry:
    """Lengths along x and the branches' lateral offset; defaults give a 275 m road (about 230 steps at 11 m/s).

    The S-curves are gentle (tightest radius 54 m, 2.2 m/s^2 sideways at 11 m/s), like a road's
    fork: with 45 m tapers out to 26 m (radius 16 m, 7.7 m/s^2) the scripted driver still made it,
    but a learned policy left the road in half of its curves (docs/results.md)."""

    start_length: float = 50.0
    taper_length: float = 75.0  # each branch's S-curve away from and back to the centre line
    branch_length: float = 30.0  # the straight part of each branch
    end_length: float = 45.0
    goal_area_length: float = 15.0  # the last metres of the end segment
    branch_offset: float = 20.0  # lateral distance of each branch from the centre line
    lane_width: float = 5.0
    off_road_margin: float = 1.0  # beyond half the lane width plus this, the car has left the road
    marker_spacing: float = 7.0  # along each branch, one marker per side this often
    marker_lateral: float = 4.5  # from the lane centre

    @property
    def fork_x(self) -> float:
        return self.start_length

    @property
    def rejoin_x(self) -> float:
        return self.start_length + 2 * self.taper_length + self.branch_length

    @property
    def end_x(self) -> float:
        return self.rejoin_x + self.end_length

    @property
    def goal_x(self) -> float:
        """Where the goal area begins."""
        return self.end_x - self.goal_area_length


# lane keys (from, to) of each route, in driving order
ROUTE_LANES: tuple[tuple[tuple[str, str], ...], ...] = (
    (("start", "fork"), ("fork", "left_a"), ("left_a", "left_b"), ("left_b", "rejoin"), ("rejoin", "end")),
    (
        ("start", "fork"),
        ("fork", "right_a"),
        ("right_a", "right_b"),
        ("right_b", "rejoin"),
        ("rejoin", "end"),
    ),
)
BRANCH_NODES = (
    {"left_a", "left_b"},
    {"right_a", "right_b"},
)  # a lane ending or starting here is on that branch


def _taper(x0: float, x1: float, y0: float, y1: float, width: float, lines: list) -> SineLane:
    """An S-curve from (x0, y0) to (x1, y1): a straight base line with a half-period sine offset."""
    mid = (y0 + y1) / 2
    amplitude = (y1 - y0) / 2
    # lateral offset = amplitude * sin(pi s / L - pi / 2): -amplitude at s = 0, +amplitude at s = L
    return SineLane(
        [x0, mid], [x1, mid], amplitude, np.pi / (x1 - x0), -np.pi / 2, width=width, line_types=lines
    )


def make_network(g: ForkGeometry) -> RoadNetwork:
    net = RoadNetwork()
    # Dashed borders everywhere: a frame does not show the speed, and dashes moving from frame to
    # frame do, where solid borders do not (with solid borders on the start and the left branch,
    # the camera policy left the road in the left branch's first curve twice as often as on the
    # dashed right one). The branches differ by their markers' colours (make_markers).
    s = LineType.STRIPED
    w = g.lane_width
    net.add_lane("start", "fork", StraightLane([0.0, 0.0], [g.fork_x, 0.0], width=w, line_types=[s, s]))
    for route, sign, lines in ((LEFT, -1.0, [s, s]), (RIGHT, 1.0, [s, s])):
        name = ROUTE_NAMES[route]
        y = sign * g.branch_offset
        xa = g.fork_x + g.taper_length
        xb = xa + g.branch_length
        net.add_lane("fork", f"{name}_a", _taper(g.fork_x, xa, 0.0, y, w, lines))
        net.add_lane(f"{name}_a", f"{name}_b", StraightLane([xa, y], [xb, y], width=w, line_types=lines))
        net.add_lane(f"{name}_b", "rejoin", _taper(xb, g.rejoin_x, y, 0.0, w, lines))
    net.add_lane("rejoin", "end", StraightLane([g.rejoin_x, 0.0], [g.end_x, 0.0], width=w, line_types=[s, s]))
    return net


def _decoration(obj: RoadObject) -> RoadObject:
    """Markers are scenery: never collided with (and so never recoloured by a hit), cheap to step."""
    obj.collidable = False
    obj.check_collisions = False
    return obj


def make_markers(road: Road, g: ForkGeometry) -> list[RoadObject]:
    """Yellow obstacles along the left branch, blue landmarks along the right, and a finish line of
    both colours across the goal area: every frame tells the two branches and the goal apart."""
    markers: list[RoadObject] = []
    for route, kind in ((LEFT, Obstacle), (RIGHT, Landmark)):
        name = ROUTE_NAMES[route]
        for key in (("fork", f"{name}_a"), (f"{name}_a", f"{name}_b"), (f"{name}_b", "rejoin")):
            lane = road.network.get_lane((*key, 0))
            for s in np.arange(g.marker_spacing / 2, lane.length, g.marker_spacing):
                # skip the first and last metres of the tapers, where both branches still overlap
                if (
                    key[0] == "fork"
                    and s < 0.35 * lane.length
                    or key[1] == "rejoin"
                    and s > 0.65 * lane.length
                ):
                    continue
                for side in (-1.0, 1.0):
                    markers.append(
                        _decoration(
                            kind(road, lane.position(s, side * g.marker_lateral), heading=lane.heading_at(s))
                        )
                    )
    end = road.network.get_lane(("rejoin", "end", 0))
    for k, lateral in enumerate(np.linspace(-g.lane_width / 2, g.lane_width / 2, 4)):
        for row, s in enumerate((g.goal_x - g.rejoin_x, end.length - 1.0)):
            kind = Obstacle if (k + row) % 2 == 0 else Landmark
            markers.append(_decoration(kind(road, end.position(s, lateral), heading=0.0)))
    return markers


def route_lanes(network: RoadNetwork, route: int) -> list[AbstractLane]:
    return [network.get_lane((a, b, 0)) for a, b in ROUTE_LANES[route]]
