"""TSPLIB files: EUC_2D instances (NODE_COORD_SECTION) and tours, with TSPLIB's integer rounding."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

SUPPORTED_EDGE_WEIGHTS = ("EUC_2D",)


class TsplibError(ValueError):
    """A file that is not a TSPLIB instance this parser understands."""


@dataclass(frozen=True)
class Instance:
    name: str
    coords: np.ndarray  # (n, 2), in file order (TSPLIB node k is row k - 1)

    def distances(self) -> np.ndarray:
        """nint(sqrt(dx² + dy²)), the EUC_2D metric."""
        d = np.linalg.norm(self.coords[:, None, :] - self.coords[None, :, :], axis=-1)
        return np.floor(d + 0.5).astype(np.int64)


def _split_header(line: str) -> tuple[str, str]:
    key, _, value = line.partition(":")
    return key.strip().upper(), value.strip()


def parse_instance(text: str, source: str = "<text>") -> Instance:
    header: dict[str, str] = {}
    lines = iter(text.splitlines())
    for raw in lines:
        line = raw.strip()
        if not line:
            continue
        if line.upper().startswith("NODE_COORD_SECTION"):
            break
        if line.upper().endswith("_SECTION"):
            raise TsplibError(f"{source}: unsupported {line.split()[0]} (only NODE_COORD_SECTION instances)")
        if line.upper() == "EOF" or ":" not in line:
            raise TsplibError(f"{source}: expected 'KEY : VALUE' or NODE_COORD_SECTION, got {line!r}")
        key, value = _split_header(line)
        header[key] = value
    else:
        raise TsplibError(f"{source}: no NODE_COORD_SECTION")

    kind = header.get("EDGE_WEIGHT_TYPE")
    if kind not in SUPPORTED_EDGE_WEIGHTS:
        raise TsplibError(f"{source}: unsupported EDGE_WEIGHT_TYPE {kind!r} (supported: {', '.join(SUPPORTED_EDGE_WEIGHTS)})")
    if header.get("TYPE", "TSP").split()[0].upper() != "TSP":
        raise TsplibError(f"{source}: unsupported TYPE {header['TYPE']!r} (only TSP)")
    try:
        dimension = int(header["DIMENSION"])
    except (KeyError, ValueError) as e:
        raise TsplibError(f"{source}: missing or invalid DIMENSION") from e

    coords = _read_coords(lines, dimension, source)
    return Instance(header.get("NAME", Path(source).stem), coords)


def _read_coords(lines, dimension: int, source: str) -> np.ndarray:
    coords = np.full((dimension, 2), np.nan)
    for raw in lines:
        line = raw.strip()
        if not line:
            continue
        if line.upper() == "EOF":
            break
        fields = line.split()
        try:
            node, x, y = int(fields[0]), float(fields[1]), float(fields[2])
        except (IndexError, ValueError) as e:
            raise TsplibError(f"{source}: bad coordinate line {line!r}") from e
        if not 1 <= node <= dimension:
            raise TsplibError(f"{source}: node {node} outside 1..{dimension}")
        coords[node - 1] = (x, y)
    missing = np.flatnonzero(np.isnan(coords[:, 0]))
    if missing.size:
        raise TsplibError(f"{source}: {missing.size} of {dimension} nodes have no coordinates (first: {missing[0] + 1})")
    if not np.isfinite(coords).all():
        raise TsplibError(f"{source}: non-finite coordinates")
    return coords


def read_instance(path: Path) -> Instance:
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise TsplibError(f"{path}: cannot read: {e}") from e
    return parse_instance(text, str(path))


def read_tour(path: Path) -> np.ndarray:
    """A TOUR_SECTION as 0-based node indices (TSPLIB numbers from 1, ends with -1)."""
    text = Path(path).read_text().split("TOUR_SECTION", 1)
    if len(text) != 2:
        raise TsplibError(f"{path}: no TOUR_SECTION")
    nodes = []
    for token in text[1].split():
        if token in ("-1", "EOF"):
            break
        nodes.append(int(token) - 1)
    return np.array(nodes, dtype=np.int64)


def tour_length(distances: np.ndarray, tour, closed: bool = True) -> int:
    tour = np.asarray(tour, dtype=np.int64)
    length = int(distances[tour[:-1], tour[1:]].sum())
    return length + int(distances[tour[-1], tour[0]]) if closed else length


def read_optima(path: Path) -> dict[str, int]:
    """``name : length`` lines (optimal-lengths.txt)."""
    optima = {}
    for line in Path(path).read_text().splitlines():
        name, sep, value = line.partition(":")
        if sep:
            optima[name.strip()] = int(value)
    return optima
