"""``sge sim``: look at a world (``view``) or export a segmentation data set (``dataset``)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from sim_bridge.worlds import WORLDS, make_world

AXIS_CHOICES = ("X", "Y", "Z", "-X", "-Y", "-Z")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sge sim", description="simulator tools")
    sub = parser.add_subparsers(dest="command", required=True)
    view = sub.add_parser("view", help="top-down class map + camera frame triple of a world or mesh file")
    source = view.add_mutually_exclusive_group(required=True)
    source.add_argument("--world", choices=WORLDS, help="a generated world")
    source.add_argument("--mesh", type=Path, help="an OBJ/PLY/STL/DAE/glTF/GLB file")
    view.add_argument("--seed", type=int, default=0)
    view.add_argument(
        "--up-axis", type=str.upper, choices=AXIS_CHOICES, help="override the up axis the mesh file says or its data show"
    )
    view.add_argument("--scale", type=float, default=1.0, help="mesh units to metres")
    view.add_argument("--out", type=Path, default=Path("results/sim/view"))
    sub.add_parser(
        "dataset", help="export RGB + label images for segmentation training (see its --help)", add_help=False
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(argv or [])
    if argv[:1] == ["dataset"]:
        from sim_bridge.dataset import main as dataset_main

        return int(dataset_main(argv[1:]) or 0)
    args = _parser().parse_args(argv)
    return _view(args)


def _view(args: argparse.Namespace) -> int:
    from sim_bridge.view import view

    started = time.perf_counter()
    if args.mesh is not None:
        from sim_bridge.mesh_import import load_mesh

        if not args.mesh.is_file():
            print(f"sge sim view: no such file {args.mesh}")
            return 2
        try:
            world = load_mesh(args.mesh, up_axis=args.up_axis, scale=args.scale)
        except (ValueError, OSError) as error:
            print(f"sge sim view: cannot import {args.mesh}: {error}")
            return 2
    else:
        world = make_world(args.world, seed=args.seed)
    built = time.perf_counter() - started
    paths = view(world, args.out)
    x, y, yaw = world.spawn
    print(
        f"{world.name}: {len(world.mesh.faces)} faces, built in {built:.2f} s, extents {world.mesh.extents.round(1).tolist()} m"
    )
    if "up_axis" in world.meta:
        from sim_bridge.mesh_geometry import describe

        print(f"up axis {world.meta['up_axis']} ({world.meta['up_axis_source']})")
        for line in describe(world.meta["names"]):
            print(line)
    print(
        f"spawn x={x:.2f} y={y:.2f} yaw={yaw:.2f}, region {[round(v, 1) for v in world.meta.get('region', [])]}"
    )
    print("labelled class areas [m^2]:")
    for name, area in sorted(world.class_areas().items(), key=lambda kv: -kv[1]):
        print(f"  {name:<13} {area:10.1f}")
    for path in paths:
        print(f"wrote {path}")
    return 0
