"""Scene entities for the exploration's state (candidates, waypoints, the plan, the goal, taboo cubes, the
relocation graph), in the Foxglove app's 3D panel."""

from __future__ import annotations

import numpy as np
from foxglove import messages as fg

from schemas import Message, NavGoal, Plan, RelocationGraph, TabooList, ValidatedWaypoints, WaypointCandidates

CANDIDATE = fg.Color(r=1.0, g=0.85, b=0.1, a=0.9)
WAYPOINT = fg.Color(r=0.1, g=0.8, b=0.2, a=0.9)
ROUTE = fg.Color(r=0.2, g=0.5, b=1.0, a=1.0)
GOAL = fg.Color(r=1.0, g=0.2, b=0.8, a=1.0)
TABOO_CUBE = fg.Color(r=1.0, g=0.1, b=0.1, a=0.35)
GRAPH = fg.Color(r=0.6, g=0.6, b=0.6, a=0.8)
EXPLORED_CUBE = fg.Color(r=0.3, g=0.7, b=1.0, a=0.15)


def timestamp(stamp: float) -> fg.Timestamp:
    sec = int(np.floor(stamp))
    return fg.Timestamp(sec=sec, nsec=min(int(round((stamp - sec) * 1e9)), 999_999_999))


def at(x: float, y: float, z: float) -> fg.Pose:
    return fg.Pose(position=fg.Vector3(x=float(x), y=float(y), z=float(z)), orientation=fg.Quaternion(w=1.0))


def scene_entity(msg: Message, id_: str, **primitives) -> fg.SceneEntity:
    return fg.SceneEntity(timestamp=timestamp(msg.stamp), frame_id=msg.header.frame_id, id=id_, frame_locked=True,
                          **primitives)


def entity(msg: Message, id_: str, **primitives) -> fg.SceneUpdate:
    """One scene entity replacing the last one of the same id."""
    return fg.SceneUpdate(entities=[scene_entity(msg, id_, **primitives)])


def spheres(points: np.ndarray, size: float, colour: fg.Color) -> list[fg.SpherePrimitive]:
    return [fg.SpherePrimitive(pose=at(*p), size=fg.Vector3(x=size, y=size, z=size), color=colour) for p in points]


def cubes(centres: np.ndarray, sizes, colour: fg.Color) -> list[fg.CubePrimitive]:
    return [fg.CubePrimitive(pose=at(*c), size=fg.Vector3(x=s, y=s, z=s), color=colour)
            for c, s in zip(centres, np.broadcast_to(sizes, len(centres)), strict=True)]


def line(points: np.ndarray, colour: fg.Color, kind=fg.LinePrimitiveLineType.LineStrip) -> fg.LinePrimitive:
    return fg.LinePrimitive(type=kind, pose=at(0, 0, 0), thickness=0.08, points=[fg.Point3(x=x, y=y, z=z) for x, y, z in points],
                            color=colour)


def candidates(msg: WaypointCandidates) -> fg.SceneUpdate:
    return entity(msg, "candidates", spheres=spheres(msg.points, 0.3, CANDIDATE))


def waypoints(msg: ValidatedWaypoints) -> fg.SceneUpdate:
    return entity(msg, "waypoints", spheres=spheres(msg.points, 0.45, WAYPOINT))


def plan(msg: Plan) -> fg.SceneUpdate:
    lines = [line(msg.points, ROUTE)] if len(msg.points) > 1 else []
    return entity(msg, "plan", lines=lines, spheres=spheres(msg.points[:1], 0.6, ROUTE))


def goal(msg: NavGoal) -> fg.SceneUpdate:
    p = msg.position
    return entity(msg, "goal", spheres=[] if msg.cancel else spheres(np.array([[p.x, p.y, p.z]]), 0.8, GOAL))


def taboo(msg: TabooList) -> fg.SceneUpdate:
    return entity(msg, "taboo", cubes=cubes(msg.centres, 2 * msg.half_sizes, TABOO_CUBE))


def graph(msg: RelocationGraph) -> fg.SceneUpdate:
    ends = msg.nodes[msg.edges.reshape(-1)] if len(msg.edges) else np.empty((0, 3))
    lines = [line(ends, GRAPH, fg.LinePrimitiveLineType.LineList)] if len(ends) else []
    return entity(msg, "relocation_graph", lines=lines, spheres=spheres(msg.nodes, 0.25, GRAPH))
