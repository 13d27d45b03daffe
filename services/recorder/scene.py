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
IDENTITY = fg.Quaternion(w=1.0)  # Foxglove's messages are immutable, so one object serves every pose


def timestamp(stamp: float) -> fg.Timestamp:
    sec = int(np.floor(stamp))
    return fg.Timestamp(sec=sec, nsec=min(int(round((stamp - sec) * 1e9)), 999_999_999))


def at(x: float, y: float, z: float) -> fg.Pose:
    return fg.Pose(position=fg.Vector3(x=float(x), y=float(y), z=float(z)), orientation=IDENTITY)


def extent(size: float) -> fg.Vector3:
    return fg.Vector3(x=size, y=size, z=size)


def scene_entity(msg: Message, id_: str, **primitives) -> fg.SceneEntity:
    return fg.SceneEntity(timestamp=timestamp(msg.stamp), frame_id=msg.header.frame_id, id=id_, frame_locked=True,
                          **primitives)


def entity(msg: Message, id_: str, **primitives) -> fg.SceneUpdate:
    """One scene entity replacing the last one of the same id."""
    return fg.SceneUpdate(entities=[scene_entity(msg, id_, **primitives)])


def rows(points: np.ndarray) -> list[list[float]]:
    """(x, y, z) rows as plain floats: several times cheaper to hand to Foxglove's messages than numpy scalars."""
    return np.asarray(points, float).reshape(-1, 3).tolist()


def poses(points: np.ndarray) -> list[fg.Pose]:
    return [fg.Pose(position=fg.Vector3(x=x, y=y, z=z), orientation=IDENTITY) for x, y, z in rows(points)]


def spheres(points: np.ndarray, size: float, colour: fg.Color) -> list[fg.SpherePrimitive]:
    size = extent(size)
    return [fg.SpherePrimitive(pose=pose, size=size, color=colour) for pose in poses(points)]


def cubes(centres: np.ndarray, sizes, colour: fg.Color) -> list[fg.CubePrimitive]:
    """Cubes of one size (the explored voxels) or each its own (taboo regions)."""
    if np.ndim(sizes) == 0:
        extents = [extent(float(sizes))] * len(centres)
    else:
        extents = [extent(s) for s in np.asarray(sizes, float).tolist()]
    return [fg.CubePrimitive(pose=pose, size=size, color=colour)
            for pose, size in zip(poses(centres), extents, strict=True)]


def line(points: np.ndarray, colour: fg.Color, kind=fg.LinePrimitiveLineType.LineStrip) -> fg.LinePrimitive:
    points = [fg.Point3(x=x, y=y, z=z) for x, y, z in rows(points)]
    return fg.LinePrimitive(type=kind, pose=at(0, 0, 0), thickness=0.08, points=points, color=colour)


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
