"""ROS messages built with rosbags' own typestore (what a ROS driver would publish), from numpy arrays."""

from __future__ import annotations

import numpy as np
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
FLOAT32, UINT32, FLOAT64, UINT16 = 7, 6, 8, 4


def cdr(msg) -> bytes:
    return bytes(TS.serialize_cdr(msg, msg.__msgtype__))


def header(stamp: float, frame: str = "map"):
    sec = int(np.floor(stamp))
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((stamp - sec) * 1e9))),
                                    frame_id=frame)


def image(pixels: np.ndarray, encoding: str, stamp: float = 1.0, pad: int = 0, bigendian: bool = False):
    """An Image of these pixels (H x W [x C]), each row followed by ``pad`` bytes."""
    h, w = pixels.shape[:2]
    rows = np.ascontiguousarray(pixels).view(np.uint8).reshape(h, -1)
    data = np.concatenate([rows, np.full((h, pad), 0xAB, np.uint8)], axis=1).reshape(-1)
    return T["sensor_msgs/msg/Image"](header=header(stamp, "camera"), height=h, width=w, encoding=encoding,
                                      is_bigendian=int(bigendian), step=rows.shape[1] + pad, data=data)


def compressed(data: bytes, fmt: str, stamp: float = 1.0):
    return T["sensor_msgs/msg/CompressedImage"](header=header(stamp, "camera"), format=fmt,
                                                data=np.frombuffer(data, np.uint8))


def camera_info(width: int, height: int, fx: float, fy: float, cx: float, cy: float, stamp: float = 1.0):
    k = np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], float)
    p = np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], float)
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return T["sensor_msgs/msg/CameraInfo"](header=header(stamp, "camera"), height=height, width=width,
                                           distortion_model="plumb_bob", d=np.zeros(5), k=k, r=np.eye(3).ravel(),
                                           p=p, binning_x=0, binning_y=0, roi=roi)


def cloud(columns: dict[str, np.ndarray], stamp: float = 1.0, frame: str = "map", pad: int = 0,
          bigendian: bool = False, height: int = 1):
    """A PointCloud2 with these fields (name -> 1-D array, its dtype the field's), packed in this order
    and ``pad`` spare bytes at the end of each point."""
    kinds = {np.dtype("float32"): FLOAT32, np.dtype("float64"): FLOAT64, np.dtype("uint32"): UINT32,
             np.dtype("uint16"): UINT16}
    order = ">" if bigendian else "<"
    names = list(columns)
    formats = [np.dtype(columns[k].dtype).newbyteorder(order) for k in names]
    offsets = list(np.cumsum([0] + [f.itemsize for f in formats[:-1]]))
    step = int(sum(f.itemsize for f in formats)) + pad
    n = len(next(iter(columns.values())))
    packed = np.zeros(n, np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step}))
    for k in names:
        packed[k] = columns[k]
    fields = [T["sensor_msgs/msg/PointField"](name=k, offset=int(o), datatype=kinds[np.dtype(columns[k].dtype)], count=1)
              for k, o in zip(names, offsets, strict=True)]
    return T["sensor_msgs/msg/PointCloud2"](header=header(stamp, frame), height=height, width=n // height,
                                            fields=fields, is_bigendian=bigendian, point_step=step,
                                            row_step=step * (n // height), data=packed.view(np.uint8).reshape(-1),
                                            is_dense=False)


def odometry(stamp: float, xyz, quat_xyzw=(0.0, 0.0, 0.0, 1.0), linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0),
             frame: str = "map", child: str = "sensor"):
    v3 = T["geometry_msgs/msg/Vector3"]
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
                                       orientation=T["geometry_msgs/msg/Quaternion"](*quat_xyzw))
    twist = T["geometry_msgs/msg/Twist"](linear=v3(*linear), angular=v3(*angular))
    return T["nav_msgs/msg/Odometry"](header=header(stamp, frame), child_frame_id=child,
                                      pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                                      twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                                                       covariance=np.zeros(36)))
