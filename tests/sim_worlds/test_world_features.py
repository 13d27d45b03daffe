"""What each world is called for: pillars and spans, flat mud, closed doors, ramp, trails, signs, trees."""

import networkx as nx
import numpy as np
import pytest

from schemas.classes import CLASS_ID

from .conftest import built


def cast(world, origin, direction):
    ranges, classes, _ = world.raycast(np.array([origin], float), np.array([direction], float))
    return float(ranges[0]), int(classes[0])


def test_mine_pillars_are_9_m_and_entries_12_m():
    mine = built("mine")
    x0, y0, x1, y1 = mine.meta["pillars"][12]  # the central pillar
    assert (x1 - x0, y1 - y0) == (9.0, 9.0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    west, _ = cast(mine, (x0 - 6.0, cy + 3.1, 1.0), (1, 0, 0))  # from mid-entry to the pillar face
    east, _ = cast(mine, (x0 - 6.0, cy + 3.1, 1.0), (-1, 0, 0))  # and back to the neighbour
    assert west + east == pytest.approx(12.0, abs=1e-3)
    south, cls = cast(mine, (cx, y0 - 6.0, 1.0), (0, 1, 0))
    north, _ = cast(mine, (cx, y1 + 6.0, 1.0), (0, -1, 0))
    assert cls == CLASS_ID["wall"] and (y1 + 6 - north) - (y0 - 6 + south) == pytest.approx(9.0, abs=1e-3)
    up, cls = cast(mine, (x0 - 6.0, cy, 1.0), (0, 0, 1))
    assert cls == CLASS_ID["ceiling"] and 3.0 <= 1.0 + up <= 4.0


def test_mine_floor_is_rough_and_mud_is_the_same_geometry():
    mine = built("mine")
    floor = mine.face_class == CLASS_ID["tunnel_floor"]
    z = mine.mesh.triangles_center[floor][:, 2]
    assert 0.0 < z.std() and np.abs(z).max() < 0.1
    px, py, rx, _ = mine.meta["mud_patches"][0]
    xs = np.linspace(px - rx - 2, px + rx + 2, 400)
    heights, classes = mine.surface_below(np.column_stack([xs, np.full_like(xs, py)]), 3.0)
    assert {CLASS_ID["mud"], CLASS_ID["tunnel_floor"]} <= set(classes.tolist())
    floorish = np.isin(classes, [CLASS_ID["mud"], CLASS_ID["tunnel_floor"]])
    assert np.abs(np.diff(heights[floorish])).max() < 0.02  # no step where the label changes


def test_mine_rubble_stands_at_least_30_cm():
    mine = built("mine")
    for x, y, _ in mine.meta["rocks"]:
        top, cls = mine.surface_below([[x, y]], 3.0)
        assert cls[0] == CLASS_ID["rock"] and top[0] > 0.3 - 0.05


def test_indoor_closed_doors_block_and_open_doorways_pass():
    indoor = built("indoor")
    doors = indoor.meta["doors"]
    assert any(c for *_, c in doors) and not all(c for *_, c in doors)
    for x, y, closed in doors:
        direction = (0, 1, 0) if y > 0 else (0, -1, 0)
        r, cls = cast(indoor, (x, 0.0, 1.0), direction)
        if closed:
            assert cls == CLASS_ID["door"] and r == pytest.approx(abs(y) - 0.025, abs=1e-3)
        else:
            assert r > abs(y) + 0.5
    lintel, cls = cast(indoor, (doors[0][0], 0.0, 2.5), (0, 1, 0) if doors[0][1] > 0 else (0, -1, 0))
    assert cls == CLASS_ID["wall"]  # wall above the doorway


def test_campus_ramp_climbs_to_the_plateau_within_15_degrees():
    campus = built("campus")
    x0, y0, x1, y1 = campus.meta["ramp"]
    plateau_h = campus.meta["plateau"][4]
    xs = np.linspace(x0 - 5, x1 + 5, 400)
    z, cls = campus.surface_below(np.column_stack([xs, np.full_like(xs, (y0 + y1) / 2)]), 10.0)
    assert z[0] == pytest.approx(0.0, abs=1e-6) and z[-1] == pytest.approx(plateau_h, abs=1e-6)
    slope = np.degrees(np.arctan(np.abs(np.diff(z)) / np.diff(xs)))
    assert slope.max() < 15.0 and plateau_h >= 1.0
    assert set(cls.tolist()) == {CLASS_ID["ground"]}
    # beside the road the plateau edge is a wall
    r, c = cast(campus, (x1 - 3.0, y1 + 10.0, 1.0), (1, 0, 0))
    assert c == CLASS_ID["wall"] and r < 3.0


def test_campus_buildings_are_enterable_and_closed_around():
    campus = built("campus")
    assert len(campus.meta["buildings"]) >= 3
    for x0, y0, x1, y1 in campus.meta["buildings"]:
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        yaws = np.linspace(0, 2 * np.pi, 180, endpoint=False)
        dirs = np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros_like(yaws)])
        z = campus.surface_below([[cx + 0.7, cy]], 3.0)[0][0]  # under the roof
        ranges, _, _ = campus.raycast(np.array([[cx + 0.7, cy, z + 1.0]]), dirs)
        inside = ranges < np.hypot(x1 - x0, y1 - y0)
        assert inside.mean() > 0.8  # walls all round but for doorways
    for x0, y0, x1, y1 in campus.meta["paths"][:2]:  # footpaths lead to doorways
        assert campus.surface_below([[(x0 + x1) / 2, (y0 + y1) / 2]], 10.0)[1][0] == CLASS_ID["trail"]


def test_campus_trees_have_crowns_above_2_m_and_signs_are_1_to_2_m():
    campus = built("campus")
    trunk = campus.face_class == CLASS_ID["tree_trunk"]
    hedge = np.abs(campus.mesh.triangles_center[:, :2]).max(axis=1) > 48.9  # the ring round the campus
    crowns = (campus.face_class == CLASS_ID["vegetation"]) & ~hedge
    assert trunk.any() and campus.mesh.triangles[crowns][:, :, 2].min() >= 2.0
    sign = campus.face_class == CLASS_ID["sign"]
    tops = campus.mesh.triangles[sign][:, :, 2].max()
    assert 1.0 <= tops <= 2.0 + 2.0  # the plateau lifts some by 2 m


def test_forest_trails_form_one_network_of_the_right_width():
    forest = built("forest_trail")
    trails = forest.meta["trails"]
    assert all(1.5 <= t["width"] <= 2.5 for t in trails)
    graph = nx.Graph()
    ends = [tuple(np.round(p, 1)) for t in trails for p in (t["points"][0], t["points"][-1])]
    for t in trails:
        graph.add_edge(tuple(np.round(t["points"][0], 1)), tuple(np.round(t["points"][-1], 1)))
    assert nx.is_connected(graph) and len(set(ends)) >= 4
    extents = forest.mesh.extents
    assert 140 <= extents[0] <= 160 and 140 <= extents[1] <= 160
    # across a trail: grass, trail of about its width, grass
    t = trails[0]
    p = np.array(t["points"][len(t["points"]) // 2])
    q = np.array(t["points"][len(t["points"]) // 2 + 1])
    normal = np.array([-(q - p)[1], (q - p)[0]]) / np.linalg.norm(q - p)
    offsets = np.linspace(-4, 4, 801)
    _, cls = forest.surface_below(p + np.outer(offsets, normal), 40.0)
    on_trail = offsets[cls == CLASS_ID["trail"]]
    assert on_trail.max() - on_trail.min() == pytest.approx(t["width"], abs=0.6)


def test_forest_terrain_rolls_gently():
    forest = built("forest_trail")
    ground = np.isin(forest.face_class, [CLASS_ID["grass"], CLASS_ID["trail"]])
    normals = forest.mesh.face_normals[ground]
    assert np.degrees(np.arccos(normals[:, 2].min())) < 15.0
    assert np.ptp(forest.mesh.triangles_center[ground][:, 2]) > 0.5
