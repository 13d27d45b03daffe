"""Embree 4 called from numba: a compiled loop casts a batch of rays in packets of eight.

embreex's ``run`` adds Python-level buffer handling to every ray and only casts from numpy arrays;
here kernels (the camera's fill-in, for one) cast the rays they pick
without a round trip through numpy. The library is the one embreex ships, so both use one Embree build.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from pathlib import Path

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types

PACKET = 8
FAR = np.float32(1e30)  # tfar of a ray without a range limit
INVALID = np.uint32(0xFFFFFFFF)
_FLOATS = 32  # RTCRayHit8 fields, 8 lanes each: 12 ray + 7 hit + instance ids (padded for any build)
_TRIANGLE, _INDEX, _VERTEX, _UINT3, _FLOAT3 = 0, 0, 1, 0x5003, 0x9003


def _library_path() -> str:
    import embreex

    found = sorted((Path(embreex.__file__).parent.parent / "embreex.libs").glob("libembree4*"))
    return str(found[0]) if found else ctypes.util.find_library("embree4") or "libembree4.so.4"


def _load(path: str) -> ctypes.CDLL:
    """The library for the scene set-up calls, and its symbols made visible to numba (also from its disk cache)."""
    llvm.load_library_permanently(path)
    lib = ctypes.CDLL(path)
    p, size = ctypes.c_void_p, ctypes.c_size_t
    for name, res, args in (
        ("rtcNewDevice", p, [ctypes.c_char_p]), ("rtcGetDeviceError", ctypes.c_int, [p]), ("rtcNewScene", p, [p]),
        ("rtcNewGeometry", p, [p, ctypes.c_int]), ("rtcCommitGeometry", None, [p]),
        ("rtcSetSharedGeometryBuffer", None, [p, ctypes.c_int, ctypes.c_uint, ctypes.c_int, p, size, size, size]),
        ("rtcAttachGeometry", ctypes.c_uint, [p, p]), ("rtcReleaseGeometry", None, [p]),
        ("rtcCommitScene", None, [p]), ("rtcReleaseScene", None, [p]),
    ):
        getattr(lib, name).restype, getattr(lib, name).argtypes = res, args
    return lib


_lib = _load(_library_path())
_intersect8 = types.ExternalFunction("rtcIntersect8", types.void(types.uintp, types.uintp, types.uintp, types.uintp))
_device = None


class Scene:
    """One static triangle mesh committed to Embree; ``handle`` is what the kernels take."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        global _device
        if _device is None:
            _device = _lib.rtcNewDevice(None)
        # shared buffers stay owned here; Embree reads vertices with 16-byte loads: one spare row
        self._vertices = np.zeros((len(vertices) + 1, 3), np.float32)
        self._vertices[:-1] = vertices
        self._faces = np.ascontiguousarray(faces, dtype=np.uint32)
        self.handle = _lib.rtcNewScene(_device)
        geometry = _lib.rtcNewGeometry(_device, _TRIANGLE)
        _lib.rtcSetSharedGeometryBuffer(geometry, _VERTEX, 0, _FLOAT3, self._vertices.ctypes.data, 0, 12, len(vertices))
        _lib.rtcSetSharedGeometryBuffer(geometry, _INDEX, 0, _UINT3, self._faces.ctypes.data, 0, 12, len(self._faces))
        _lib.rtcCommitGeometry(geometry)
        _lib.rtcAttachGeometry(self.handle, geometry)
        _lib.rtcReleaseGeometry(geometry)
        _lib.rtcCommitScene(self.handle)
        if error := _lib.rtcGetDeviceError(_device):
            raise RuntimeError(f"Embree error {error} building a scene of {len(self._faces)} triangles")

    def __del__(self):
        if getattr(self, "handle", None):
            _lib.rtcReleaseScene(self.handle)


@njit(cache=True, nogil=True)
def cast_into(scene, origins, dirs, limits, idx, ranges, faces):
    """Casts ray ``idx[k]`` for every k: from ``origins[idx[k]]`` (or the only row) along ``dirs[idx[k]]`` up to
    ``limits[idx[k]]`` (or the only one); writes range and face (inf, -1 for a miss) at ``idx[k]``."""
    block = np.empty(_FLOATS * PACKET + 16, np.float32)  # RTCRayHit8 must be 32-byte aligned
    start = (-block.ctypes.data % 32) // 4
    f = block[start : start + _FLOATS * PACKET]
    u = f.view(np.uint32)
    valid = np.empty(PACKET, np.int32)
    one_origin, one_limit = origins.shape[0] == 1, limits.shape[0] == 1
    for s in range(0, len(idx), PACKET):
        m = min(PACKET, len(idx) - s)
        for k in range(PACKET):
            i = idx[s + min(k, m - 1)]
            o, lim = (0 if one_origin else i), (0 if one_limit else i)
            valid[k] = -1 if k < m else 0
            for c in range(3):
                f[c * PACKET + k] = origins[o, c]
                f[(4 + c) * PACKET + k] = dirs[i, c]
            f[3 * PACKET + k] = 0.0  # tnear
            f[7 * PACKET + k] = 0.0  # time
            f[8 * PACKET + k] = limits[lim]  # tfar
            u[9 * PACKET + k] = INVALID  # mask: every geometry
            u[10 * PACKET + k] = 0
            u[11 * PACKET + k] = 0
            u[17 * PACKET + k] = INVALID  # primID
            u[18 * PACKET + k] = INVALID  # geomID
        _intersect8(valid.ctypes.data, scene, f.ctypes.data, 0)
        for k in range(m):
            i = idx[s + k]
            if u[18 * PACKET + k] == INVALID:
                ranges[i], faces[i] = np.inf, -1
            else:
                ranges[i], faces[i] = f[8 * PACKET + k], np.int32(u[17 * PACKET + k])
