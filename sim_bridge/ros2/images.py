"""sensor_msgs Image, CompressedImage and CameraInfo (as rosbags objects) -> SGE camera messages."""

from __future__ import annotations

import struct

import cv2
import numpy as np

from schemas import CameraInfo, DepthImage, Header, Pose, Quaternion, RgbImage, Vector3
from schemas.sensors import MAX_CAMERA_SIDE
from sim_bridge.ros2.config import CameraSettings
from sim_bridge.ros2.errors import ConversionError

RGB_CHANNELS = {"rgb8": (3, [0, 1, 2]), "bgr8": (3, [2, 1, 0]), "rgba8": (4, [0, 1, 2]), "bgra8": (4, [2, 1, 0]),
                "mono8": (1, [0, 0, 0])}  # bytes per pixel, source channel of R, G, B
DEPTH_FORMATS = {"32FC1": ("f4", 1.0), "16UC1": ("u2", 1e-3), "mono16": ("u2", 1e-3)}  # dtype, metres per unit
DEPTH_HEADER = struct.Struct("<iff")  # compressed_depth_image_transport: format, quantisation a, b


def _pixels(msg, bytes_per_pixel: int) -> np.ndarray:
    """height x (width * bytes) of the image's bytes, row padding (``step``) cut off."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if not (0 < h <= MAX_CAMERA_SIDE and 0 < w <= MAX_CAMERA_SIDE):
        raise ConversionError("size", f"image of {w} x {h} px (1..{MAX_CAMERA_SIDE} a side)")
    row = w * bytes_per_pixel
    if step < row:
        raise ConversionError("size", f"step {step} is shorter than a row of {w} px x {bytes_per_pixel} bytes")
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if data.size != h * step:
        raise ConversionError("size", f"{data.size} bytes of data for {h} rows of {step}")
    return data.reshape(h, step)[:, :row]


def rgb_from_image(msg, header: Header) -> RgbImage:
    layout = RGB_CHANNELS.get(msg.encoding)
    if layout is None:
        raise ConversionError("encoding", f"colour encoding {msg.encoding!r} (takes {', '.join(RGB_CHANNELS)})")
    channels, order = layout
    pixels = _pixels(msg, channels).reshape(int(msg.height), int(msg.width), channels)
    return RgbImage(header=header, data=np.ascontiguousarray(pixels[:, :, order]))


def depth_from_image(msg, header: Header) -> DepthImage:
    fmt = DEPTH_FORMATS.get(msg.encoding)
    if fmt is None:
        raise ConversionError("encoding", f"depth encoding {msg.encoding!r} (takes {', '.join(DEPTH_FORMATS)})")
    dtype, scale = fmt
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    raw = np.ascontiguousarray(_pixels(msg, dt.itemsize)).view(dt).reshape(int(msg.height), int(msg.width))
    return DepthImage(header=header, data=(raw.astype(np.float32) * np.float32(scale)).astype(np.float32))


def _decode(data, flags: int, what: str) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(bytes(data), np.uint8), flags) if len(data) else None
    if image is None:
        raise ConversionError("decode", f"{what}: {len(data)} bytes that do not decode as an image")
    if not (image.shape[0] <= MAX_CAMERA_SIDE and image.shape[1] <= MAX_CAMERA_SIDE):
        raise ConversionError("size", f"{what}: {image.shape[1]} x {image.shape[0]} px")
    return image


def rgb_from_compressed(msg, header: Header) -> RgbImage:
    fmt = msg.format.lower()
    if not any(kind in fmt for kind in ("jpeg", "jpg", "png")) or "compresseddepth" in fmt:
        raise ConversionError("encoding", f"compressed colour format {msg.format!r} (takes jpeg or png)")
    image = _decode(msg.data, cv2.IMREAD_COLOR, f"compressed {msg.format!r}")  # 8-bit BGR whatever was stored
    return RgbImage(header=header, data=np.ascontiguousarray(image[:, :, ::-1]))


def depth_from_compressed(msg, header: Header) -> DepthImage:
    """compressed_depth_image_transport's ``compressedDepth png``: a 12-byte header, then a 16-bit PNG of
    millimetres (16UC1) or of quantised inverse depth (32FC1: depth = a / (v - b))."""
    fmt = msg.format
    if "compressedDepth" not in fmt or not ("16UC1" in fmt or "32FC1" in fmt):
        raise ConversionError("encoding", f"compressed depth format {fmt!r} (takes 16UC1 or 32FC1 compressedDepth)")
    data = bytes(msg.data)
    if len(data) <= DEPTH_HEADER.size:
        raise ConversionError("size", f"compressed depth of {len(data)} bytes has no image after its header")
    _, a, b = DEPTH_HEADER.unpack_from(data)
    raw = _decode(data[DEPTH_HEADER.size:], cv2.IMREAD_UNCHANGED, f"compressed depth {fmt!r}")
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise ConversionError("encoding", f"compressed depth decodes to {raw.dtype} x {raw.shape}, not 16-bit grey")
    if "16UC1" in fmt:
        depth = raw.astype(np.float32) * np.float32(1e-3)
    else:
        v = raw.astype(np.float32)
        with np.errstate(divide="ignore"):
            depth = np.where(raw > 0, np.float32(a) / (v - np.float32(b)), np.nan).astype(np.float32)
    return DepthImage(header=header, data=depth)


def _k(msg) -> np.ndarray:
    k = getattr(msg, "k", None)
    k = getattr(msg, "K", None) if k is None else k  # ROS 1 spells it K
    k = np.asarray(k if k is not None else [], dtype=float).reshape(-1)
    if k.size != 9:
        raise ConversionError("field", f"camera matrix K has {k.size} values, not 9")
    return k


def camera_info(msg, header: Header, camera: CameraSettings) -> CameraInfo:
    k = _k(msg)
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if not (np.isfinite(k).all() and fx > 0 and fy > 0):
        raise ConversionError("intrinsics", f"camera matrix K = {k.tolist()} has no positive finite focal lengths")
    w, h = int(msg.width), int(msg.height)
    if not (0 < w <= MAX_CAMERA_SIDE and 0 < h <= MAX_CAMERA_SIDE):
        raise ConversionError("size", f"camera info for {w} x {h} px (1..{MAX_CAMERA_SIDE} a side)")
    return CameraInfo(header=header, width=w, height=h, fx=float(fx), fy=float(fy), cx=float(cx), cy=float(cy),
                      depth_min=camera.depth_min, depth_max=camera.depth_max, mount=mount_pose(camera.mount))


def mount_pose(mount: tuple[float, ...]) -> Pose:
    x, y, z, *q = mount
    q = np.asarray(q, float)
    norm = float(np.linalg.norm(q))
    if not norm > 0:
        raise ConversionError("field", f"camera mount quaternion {q.tolist()} is zero")
    qx, qy, qz, qw = (q / norm).tolist()
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))
