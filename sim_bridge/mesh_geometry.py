"""What an imported mesh's geometry says: which way is up, and which classes its parts' shapes allow.

Up. A file's claim (Collada's ``<up_axis>``, glTF's Y by its specification, Z for OBJ, PLY and STL)
stands unless the data contradict it: another axis has twice the face area perpendicular to it, or
more of it and under half the extent (a site is wider than it is tall, and its floors, ceilings and
terrain face up or down). An axis taken from the data points the way more of that area faces (5 %
margin, else its positive end); a claimed axis is turned over only when twice as much faces down as up.

Classes. By shape first: a face within 30° of up is ground when it has ``HEADROOM`` above it, else wall
(a floor under a table or a shelf); a face within 30° of down is ceiling when ``HEADROOM`` or more
above a surface, else ground (the underside of a slab, of terrain, of something a robot cannot pass
under); anything steeper is wall. A name's class (``mesh_import``'s keyword rule) labels all of its
part's faces only when the part's shape fits the class: a floor class needs half the part's area shaped
as ground; any other class needs the part to be less than half floor (facing up with headroom) and to
hold under a quarter of the site's floor. So a single geometry that holds a whole site and is named
after one of its pieces is labelled by shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from schemas.classes import CLASS_ID, CLASSES
from sim_bridge.world import World

COS30 = float(np.cos(np.radians(30.0)))
HEADROOM = 1.0  # m: a ground robot needs this much free space above a floor
_THIN = 0.05  # m: surfaces closer than this above a floor are its own double (z-fighting copies)
FLOOR_CLASSES = frozenset(CLASS_ID[n] for n in ("ground", "trail", "tunnel_floor", "grass", "mud"))
AXES = "XYZ"
_TO_Z_UP = {  # rows: new x, y, z in terms of the file's axes (right-handed rotations)
    "Z": np.eye(3),
    "Y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "X": np.array([[0.0, -1, 0], [0, 0, -1], [1, 0, 0]]),
}


def parse_axis(text: str) -> str:
    """'Y', 'y_up', '-Z' -> 'Y', 'Y', '-Z'."""
    spec = text.strip().upper().removesuffix("_UP")
    sign, letter = ("-", spec[1:]) if spec.startswith("-") else ("", spec.lstrip("+"))
    if letter not in _TO_Z_UP:
        raise ValueError(f"up axis must be X, Y or Z (or -X, -Y, -Z), not {text!r}")
    return sign + letter


def rotation_to_z_up(axis: str) -> np.ndarray:
    """The rotation that takes the file's ``axis`` ('Y', '-X', ...) to +z."""
    rows = _TO_Z_UP[axis[-1]].copy()
    if axis.startswith("-"):
        rows[1:] *= -1  # half a turn about the new x
    return rows


def choose_up(mesh: trimesh.Trimesh, claimed: str, claim: str) -> tuple[str, str]:
    """The up axis ('Z', '-Y', ...) of ``mesh`` in its file's axes, and why: ``claim`` names who said ``claimed``."""
    normal, area = mesh.face_normals, mesh.area_faces
    facing_up = np.array([area[normal[:, i] > COS30].sum() for i in range(3)])
    facing_down = np.array([area[normal[:, i] < -COS30].sum() for i in range(3)])
    flat = facing_up + facing_down
    extent = mesh.extents
    c, b = AXES.index(claimed[-1]), int(np.argmax(flat))
    if b != c and (flat[b] >= 2 * flat[c] or (flat[b] > flat[c] and extent[b] < extent[c] / 2)):
        axis = ("-" if facing_down[b] > 1.05 * facing_up[b] else "") + AXES[b]
        share = flat[b] / max(area.sum(), 1e-300)
        return axis, (
            f"the {claim} says {claimed}, but the data are flat along {AXES[b]}: extent {extent[b]:.1f} m "
            f"against {extent[c]:.1f} m along {AXES[c]}, and {share:.0%} of the face area faces ±{AXES[b]}"
        )
    if not claimed.startswith("-") and facing_down[c] > 2 * facing_up[c]:
        return "-" + claimed, (
            f"the {claim} says {claimed}, but the data are upside down: {facing_down[c]:.0f} m² of faces "
            f"look down its axis and {facing_up[c]:.0f} m² up"
        )
    return claimed, claim


@dataclass(frozen=True)
class PartLabel:
    name: str
    named: str  # the class its name says
    kept: bool
    why: str


def label_faces(world: World, part_of_face: np.ndarray, part_named: list[int], part_names: list[str]):
    """(face classes, one PartLabel per part whose name says a class)."""
    labels = shape_classes(world)
    area = world.mesh.area_faces
    floor = (world.mesh.face_normals[:, 2] > COS30) & (labels == CLASS_ID["ground"])
    parts = len(part_named)
    total = np.bincount(part_of_face, weights=area, minlength=parts)
    ground = np.bincount(part_of_face, weights=area * (labels == CLASS_ID["ground"]), minlength=parts)
    floor_area = np.bincount(part_of_face, weights=area * floor, minlength=parts)
    site_floor = max(float(floor_area.sum()), 1e-9)
    decisions = []
    for part, cls in enumerate(part_named):
        if cls < 0 or total[part] <= 0:
            continue
        if cls in FLOOR_CLASSES:
            share = ground[part] / total[part]
            kept, why = share >= 0.5, f"{share:.0%} of its area is shaped as floor"
        else:
            held, own = floor_area[part] / site_floor, floor_area[part] / total[part]
            kept = held < 0.25 and own < 0.5
            why = f"it holds {held:.0%} of the site's floor" if own < 0.5 else f"{own:.0%} of its area is floor"
        if kept:
            labels[part_of_face == part] = cls
        decisions.append(PartLabel(part_names[part], CLASSES[cls], bool(kept), why))
    return labels.astype(np.uint8), decisions


def shape_classes(world: World) -> np.ndarray:
    nz = world.mesh.face_normals[:, 2]
    centres = world.mesh.triangles_center
    labels = np.full(len(nz), CLASS_ID["wall"], np.int16)
    up = np.nonzero(nz > COS30)[0]
    if len(up):
        above = centres[up] + [0.0, 0.0, _THIN]
        ranges, _, _ = world.raycast(above, np.tile([0.0, 0.0, 1.0], (len(up), 1)))
        labels[up] = np.where(ranges < HEADROOM - _THIN, CLASS_ID["wall"], CLASS_ID["ground"])
    down = np.nonzero(nz < -COS30)[0]
    if len(down):
        below = centres[down] - [0.0, 0.0, 1e-3]
        ranges, _, _ = world.raycast(below, np.tile([0.0, 0.0, -1.0], (len(down), 1)))
        labels[down] = np.where(np.isfinite(ranges) & (ranges >= HEADROOM), CLASS_ID["ceiling"], CLASS_ID["ground"])
    return labels


def describe(decisions: list[PartLabel], most: int = 8) -> list[str]:
    """Lines for ``sge sim view``: names refused first, then the ones kept."""
    lines = [
        f"name {d.name!r} says {d.named}: {d.why}, {'kept' if d.kept else 'refused, labelled by shape'}"
        for d in sorted(decisions, key=lambda d: (d.kept, d.name))[:most]
    ]
    if len(decisions) > most:
        lines.append(f"... and {len(decisions) - most} more named parts")
    return lines
