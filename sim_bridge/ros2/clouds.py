"""sensor_msgs/PointCloud2 (a rosbags object) -> SGE PointCloud: x, y, z, per-point time, intensity."""

from __future__ import annotations

import numpy as np

from schemas import Header, PointCloud
from schemas.sensors import MAX_POINTS
from sim_bridge.ros2.errors import ConversionError

DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}  # sensor_msgs/PointField
# Velodyne: time (float32 s after the stamp); Ouster: t (uint32 ns after the stamp); Hesai, Livox and
# others: timestamp (float64, absolute s or ns), offset_time (uint32 ns)
TIME_FIELDS = ("time", "t", "timestamp", "time_stamp", "offset_time")
NS_ABOVE = 1e12  # a float time this large is in nanoseconds (1e12 s is past any clock)
ABSOLUTE_ABOVE = 1e6  # s: a point time this large is a clock reading, not an offset within a sweep


def _layout(msg, names: list[str]) -> np.dtype:
    """A structured dtype reading the named fields at their offsets, one point per ``point_step``."""
    fields = {f.name: f for f in msg.fields}
    order = ">" if msg.is_bigendian else "<"
    formats, offsets = [], []
    for name in names:
        f = fields[name]
        if f.datatype not in DATATYPES:
            raise ConversionError("field", f"field {name!r} has datatype {f.datatype}, not one of PointField's")
        if f.count != 1:
            raise ConversionError("field", f"field {name!r} has count {f.count}, not 1")
        dt = np.dtype(DATATYPES[f.datatype]).newbyteorder(order)
        if f.offset + dt.itemsize > msg.point_step:
            raise ConversionError("size", f"field {name!r} at offset {f.offset} runs past point_step {msg.point_step}")
        formats.append(dt)
        offsets.append(f.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(msg.point_step)})


def _points(msg, layout: np.dtype) -> np.ndarray:
    h, w, step, row = int(msg.height), int(msg.width), int(msg.point_step), int(msg.row_step)
    n = h * w
    if n > MAX_POINTS:
        raise ConversionError("size", f"{n} points, over the limit of {MAX_POINTS}")
    if row < w * step:
        raise ConversionError("size", f"row_step {row} is shorter than {w} points of {step} bytes")
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if data.size != h * row:
        raise ConversionError("size", f"{data.size} bytes of data for {h} rows of {row}")
    packed = np.ascontiguousarray(data.reshape(h, row)[:, : w * step]) if n else data[:0]
    return np.frombuffer(packed.tobytes(), dtype=layout, count=n)


def _relative_times(raw: np.ndarray, integer: bool, stamp: float) -> np.ndarray:
    """Seconds after the stamp, whatever the driver's unit and origin."""
    t = raw.astype(np.float64)
    if integer or (t.size and np.nanmax(np.abs(t)) > NS_ABOVE):
        t = t * 1e-9
    if t.size and np.nanmedian(np.abs(t)) > ABSOLUTE_ABOVE:
        t = t - stamp
    return t.astype(np.float32)


def cloud_from_ros(msg, header: Header) -> PointCloud:
    present = {f.name for f in msg.fields}
    missing = [a for a in "xyz" if a not in present]
    if missing:
        raise ConversionError("field", f"point cloud has no {', '.join(missing)} field (has {sorted(present)})")
    time_name = next((name for name in TIME_FIELDS if name in present), None)
    names = ["x", "y", "z"] + ([time_name] if time_name else []) + (["intensity"] if "intensity" in present else [])
    points = _points(msg, _layout(msg, names))
    xyz = np.stack([points[a].astype(np.float32) for a in "xyz"], axis=1).reshape(-1, 3)
    keep = np.isfinite(xyz).all(axis=1)  # NaN points: a driver's "no return" (is_dense false)
    time = None
    if time_name:
        kind = points.dtype.fields[time_name][0].kind
        time = _relative_times(points[time_name], kind in "iu", header.stamp)
        keep &= np.isfinite(time)
        time = time[keep]
        if time.size and time.min() == time.max():
            time = None  # one time for every point says nothing (and kiss_icp aborts on it)
    intensity = points["intensity"].astype(np.float32)[keep] if "intensity" in names else None
    return PointCloud(header=header, xyz=np.ascontiguousarray(xyz[keep]), time=time, intensity=intensity)
