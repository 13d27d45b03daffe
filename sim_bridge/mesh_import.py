"""Import an external mesh (OBJ, PLY, STL, Collada .dae, glTF/GLB) as a labelled, z-up World.

Up axis. ``up_axis`` ("X", "Y" or "Z") overrides everything. Otherwise: Collada files say theirs in
``<up_axis>``; glTF is Y-up by its specification; OBJ, PLY and STL are taken as Z-up. One exception:
MeshLab (VCGLib) writes ``<up_axis>Y_UP</up_axis>`` into every Collada file whatever the data, so
for files it authored the up axis is inferred from the geometry instead: the axis that most face
area is perpendicular to (floors and ceilings outweigh walls). Collada ``<unit meter=...>`` is
applied, then ``scale``.

Labelling rule, per face:
1. Names. Each geometry's, node's and material's name is split into words (camelCase, digits and
   punctuation separate words); the first keyword group that starts one of the words gives the class
   of all that geometry's faces: mud|water|puddle|pond -> mud; grass|lawn -> grass; tree|trunk ->
   tree_trunk; bush|shrub|hedge|foliage|leaf|leaves|vegetation -> vegetation; rock|stone|boulder ->
   rock; door -> door; sign -> sign; wall|building -> wall; ceiling|roof -> ceiling; trail|path ->
   trail; tunnel -> tunnel_floor; road|floor|ground|terrain|pavement -> ground. The file's own name
   is not used.
2. Slope, for faces no name labelled: normal z > cos 30° -> ground (floor-like); normal z < -cos 30°
   -> ceiling when a surface lies below it, else ground (the underside of a floor slab or terrain);
   anything steeper -> wall.

Spawn: in the largest connected drivable area of a top-down raster, the point nearest its centre
with 1.5 m clearance (or 80 % of the best available); facing the longest free horizontal ray.
``meta["region"]`` is that area's bounding box.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import trimesh

from schemas.classes import CLASS_ID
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
COS30 = float(np.cos(np.radians(30.0)))
_TO_Z_UP = {  # rows: new x, y, z in terms of the file's axes (right-handed rotations)
    "Z": np.eye(3),
    "Y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "X": np.array([[0.0, -1, 0], [0, 0, -1], [1, 0, 0]]),
}


def load_mesh(path: str | Path, up_axis: str | None = None, scale: float = 1.0) -> World:
    path = Path(path)
    if path.suffix.lower() == ".dae":
        with warnings.catch_warnings():  # pycollada still builds numpy.matrix objects
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            parts, declared, source, unit = _read_collada(path)
    else:
        parts, declared, source, unit = _read_trimesh(path)
    if not parts:
        raise ValueError(f"{path}: no triangles to import")
    vertices = np.concatenate([p[0] for p in parts])
    if up_axis is not None:
        axis, source = up_axis.strip().upper()[:1], "argument"
        if axis not in _TO_Z_UP:
            raise ValueError(f"up_axis must be X, Y or Z, not {up_axis!r}")
    elif declared is None:
        axis, source = _infer_up(parts), source
    else:
        axis = declared
    rotation = _TO_Z_UP[axis]
    offsets = np.cumsum([0] + [len(p[0]) for p in parts])[:-1]
    faces = np.concatenate([p[1] + off for p, off in zip(parts, offsets, strict=True)])
    mesh = trimesh.Trimesh(vertices=vertices @ rotation.T * (unit * scale), faces=faces, process=False)
    named = np.concatenate([np.full(len(p[1]), _class_from_names(p[2]), np.int16) for p in parts])
    world = World(name=path.stem, mesh=mesh, face_class=np.zeros(len(faces), np.uint8))
    world.face_class = _label_faces(world, named)
    present = sorted({int(c) for c in np.unique(world.face_class)})
    world.meta = {
        "source": str(path),
        "up_axis": axis,
        "up_axis_source": source,
        "scale": unit * scale,
        "classes": [name for name, i in CLASS_ID.items() if i in present],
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
    tools = " ".join(str(c.authoring_tool) for c in dae.assetInfo.contributors)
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
    if "vcglib" in tools.lower() or "meshlab" in tools.lower():
        return parts, None, "geometry (MeshLab writes Y_UP whatever the data)", unit
    declared = str(dae.assetInfo.upaxis or "Y_UP")[:1]
    return parts, declared, "file", unit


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


def _infer_up(parts) -> str:
    area = np.zeros(3)
    for vertices, faces, _ in parts:
        tri = vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area += np.abs(cross).sum(axis=0) / 2
    return "XYZ"[int(np.argmax(area))]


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


def _label_faces(world: World, named: np.ndarray) -> np.ndarray:
    nz = world.mesh.face_normals[:, 2]
    labels = np.where(nz > COS30, CLASS_ID["ground"], CLASS_ID["wall"]).astype(np.int16)
    down = np.nonzero((nz < -COS30) & (named < 0))[0]
    if len(down):
        below = world.mesh.triangles_center[down] - [0.0, 0.0, 1e-3]
        ranges, _, _ = world.raycast(below, np.tile([0.0, 0.0, -1.0], (len(down), 1)))
        labels[down] = np.where(np.isfinite(ranges), CLASS_ID["ceiling"], CLASS_ID["ground"])
    labels = np.where(named >= 0, named, labels)
    return labels.astype(np.uint8)
