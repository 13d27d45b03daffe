"""Import an external mesh (OBJ, PLY, STL, Collada .dae, glTF/GLB) as a labelled, z-up World.

Up axis. ``up_axis`` ("X", "-Y", ...) overrides everything. Otherwise the file's claim (Collada's
``<up_axis>``, Y for glTF by its specification, Z for OBJ, PLY and STL) is checked against the geometry
and overridden, with a warning, where the data contradict it (``mesh_geometry.choose_up``). Collada
``<unit meter=...>`` is applied, then ``scale``.

Labels. Each geometry's, node's and material's name is split into words (camelCase, digits and
punctuation separate words); the first keyword group that starts one of the words gives a class:
mud|water|puddle|pond -> mud; grass|lawn -> grass; tree|trunk -> tree_trunk;
bush|shrub|hedge|foliage|leaf|leaves|vegetation -> vegetation; rock|stone|boulder -> rock;
door -> door; sign -> sign; wall|building -> wall; ceiling|roof -> ceiling; trail|path -> trail;
tunnel -> tunnel_floor; road|floor|ground|terrain|pavement -> ground. The file's own name is not used.
That class labels the part when its shape fits it; every other face is labelled by its shape
(``mesh_geometry.label_faces``).

Spawn: in the largest connected drivable area of a top-down raster, the point nearest its centre
with 1.5 m clearance (or 80 % of the best available); facing the longest free horizontal ray.
``meta["region"]`` is that area's bounding box.
"""

from __future__ import annotations

import logging
import re
import warnings
from pathlib import Path

import numpy as np
import trimesh

from schemas.classes import CLASS_ID
from sim_bridge.mesh_geometry import choose_up, label_faces, parse_axis, rotation_to_z_up
from sim_bridge.world import World
from sim_bridge.worlds.topdown import pick_spawn, top_down

KEYWORDS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("mud", ("mud", "water", "puddle", "pond")),
    ("grass", ("grass", "lawn")),
    ("tree_trunk", ("tree", "trunk")),
    ("vegetation", ("bush", "shrub", "hedge", "foliage", "leaf", "leaves", "vegetation")),
    ("rock", ("rock", "stone", "boulder")),
    ("door", ("door",)),
    ("sign", ("sign",)),
    ("wall", ("wall", "building")),
    ("ceiling", ("ceiling", "roof")),
    ("trail", ("trail", "path")),
    ("tunnel_floor", ("tunnel",)),
    ("ground", ("road", "floor", "ground", "terrain", "pavement")),
)
log = logging.getLogger("sge.sim_bridge.mesh_import")


def load_mesh(path: str | Path, up_axis: str | None = None, scale: float = 1.0) -> World:
    path = Path(path)
    if path.suffix.lower() == ".dae":
        with warnings.catch_warnings():  # pycollada still builds numpy.matrix objects
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            parts, claimed, claim, unit = _read_collada(path)
    else:
        parts, claimed, claim, unit = _read_trimesh(path)
    if not parts:
        raise ValueError(f"{path}: no triangles to import")
    vertices = np.concatenate([p[0] for p in parts])
    offsets = np.cumsum([0] + [len(p[0]) for p in parts])[:-1]
    faces = np.concatenate([p[1] + off for p, off in zip(parts, offsets, strict=True)])
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    if up_axis is not None:
        axis, reason = parse_axis(up_axis), "argument"
    else:
        axis, reason = choose_up(mesh, claimed, claim)
        if reason != claim:
            log.warning("%s: up axis %s, not %s: %s", path.name, axis, claimed, reason)
    mesh.vertices = vertices @ rotation_to_z_up(axis).T * (unit * scale)  # drops the file-axis normals cached above
    part_of_face = np.repeat(np.arange(len(parts)), [len(p[1]) for p in parts])
    world = World(name=path.stem, mesh=mesh, face_class=np.zeros(len(faces), np.uint8))
    world.face_class, decisions = label_faces(
        world, part_of_face, [_class_from_names(p[2]) for p in parts], [_part_name(p[2]) for p in parts]
    )
    present = sorted({int(c) for c in np.unique(world.face_class)})
    world.meta = {
        "source": str(path),
        "up_axis": axis,
        "up_axis_source": reason,
        "scale": unit * scale,
        "classes": [name for name, i in CLASS_ID.items() if i in present],
        "names": decisions,
    }
    spawn, region = pick_spawn(world, top_down(world))
    if spawn is not None:
        world.spawn = spawn
    world.meta["region"] = (
        region if region is not None else [float(v) for v in (*world.bounds[0, :2], *world.bounds[1, :2])]
    )
    return world


def _read_collada(path: Path):
    import collada

    dae = collada.Collada(
        str(path), ignore=[collada.common.DaeUnsupportedError, collada.common.DaeBrokenRefError]
    )
    unit = float(dae.assetInfo.unitmeter or 1.0)
    node_names = _collada_node_names(dae)
    parts = []
    for bound in dae.scene.objects("geometry"):
        for prim in bound.primitives():
            if not hasattr(prim, "vertex_index"):
                continue  # lines and points carry no surface
            tris = prim if np.asarray(prim.vertex_index).ndim == 2 else prim.triangleset()
            index = np.asarray(tris.vertex_index).reshape(-1, 3)
            if len(index):
                names = [bound.original.name, bound.original.id, getattr(prim.material, "name", None)]
                parts.append(
                    (np.asarray(tris.vertex, float), index, names + node_names.get(bound.original.id, []))
                )
    return parts, parse_axis(str(dae.assetInfo.upaxis or "Y_UP")), "file", unit


def _collada_node_names(dae) -> dict[str, list[str]]:
    """Geometry id -> names of the scene nodes above it."""
    import collada

    found: dict[str, list[str]] = {}

    def walk(node, names):
        for child in getattr(node, "children", []):
            if isinstance(child, collada.scene.GeometryNode):
                found.setdefault(child.geometry.id, []).extend(names)
            elif isinstance(child, collada.scene.Node):
                walk(child, names + [child.id])

    for node in dae.scene.nodes:
        walk(node, [getattr(node, "id", None)])
    return found


def _read_trimesh(path: Path):
    scene = trimesh.load(str(path), force="scene")
    parts = []
    for node in scene.graph.nodes_geometry:
        transform, key = scene.graph[node]
        geometry = scene.geometry[key]
        if not hasattr(geometry, "faces") or len(geometry.faces) == 0:
            continue
        material = getattr(getattr(geometry, "visual", None), "material", None)
        names = [n for n in (node, key, getattr(material, "name", None)) if n not in (path.name, path.stem)]
        vertices = trimesh.transform_points(np.asarray(geometry.vertices, float), transform)
        parts.append((vertices, np.asarray(geometry.faces, np.int64), names))
    if path.suffix.lower() in (".gltf", ".glb"):
        return parts, "Y", "glTF specification", 1.0
    return parts, "Z", "default for this format", 1.0


def _words(name: str) -> list[str]:
    spaced = re.sub(r"([a-z])([A-Z])", r"\1 \2", name)
    return [w for w in re.split(r"[^a-z]+", spaced.lower()) if w]


def _class_from_names(names) -> int:
    """Class id from the first matching keyword group, -1 when no name says anything."""
    words = [w for n in names if n for w in _words(str(n))]
    for cls, keys in KEYWORDS:
        if any(w.startswith(k) for w in words for k in keys):
            return CLASS_ID[cls]
    return -1


def _part_name(names) -> str:
    return next((str(n) for n in names if n), "unnamed")
