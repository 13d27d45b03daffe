"""Seeded procedural worlds and the loader that also takes external mesh files.

``make_world(name, seed, **params)`` builds one of WORLDS; ``load_world(spec, seed)`` takes a
generator name or a mesh file path. Every world's ``meta`` holds ``classes`` (the class names it
promises) and ``region`` ([xmin, ymin, xmax, ymax] of the drivable area).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from sim_bridge.world import World

_GENERATORS: dict[str, tuple[str, str]] = {
    "box": ("sim_bridge.worlds.box", "make_box"),
    "campus": ("sim_bridge.worlds.campus", "make_campus"),
    "forest_trail": ("sim_bridge.worlds.forest_trail", "make_forest_trail"),
    "mine": ("sim_bridge.worlds.mine", "make_mine"),
    "indoor": ("sim_bridge.worlds.indoor", "make_indoor"),
}
WORLDS: tuple[str, ...] = tuple(_GENERATORS)


def make_world(name: str, seed: int = 0, **params) -> World:
    if name not in _GENERATORS:
        raise ValueError(f"unknown world {name!r}; choose one of {', '.join(WORLDS)}")
    module, function = _GENERATORS[name]
    return getattr(importlib.import_module(module), function)(seed=seed, **params)


def load_world(spec: str, seed: int = 0) -> World:
    """A generator name, or a path to an OBJ/PLY/STL/DAE/glTF/GLB file."""
    check_world(spec)
    if spec in _GENERATORS:
        return make_world(spec, seed=seed)
    from sim_bridge.mesh_import import load_mesh

    world = load_mesh(spec)
    world.seed = seed
    return world


def check_world(spec: str) -> None:
    """``ValueError`` unless ``load_world`` takes ``spec`` (a generator name or a file), without building it."""
    if spec not in _GENERATORS and not Path(spec).is_file():
        raise ValueError(f"{spec!r} is neither a world ({', '.join(WORLDS)}) nor a mesh file")
