"""Poses and their conversion to 4 x 4 transforms."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator
from scipy.spatial.transform import Rotation

from schemas.base import Coordinate, Finite

UNIT_TOLERANCE = 0.01  # on the squared norm, as tf2 checks a transform's quaternion


def wrap_angle(angle):
    """An angle (rad, a number or an array) brought into (-π, π]: a heading difference either way round."""
    return np.angle(np.exp(1j * angle))


class Vector3(BaseModel):
    model_config = ConfigDict(frozen=True)

    x: Coordinate = 0.0
    y: Coordinate = 0.0
    z: Coordinate = 0.0

    def array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @classmethod
    def of(cls, v) -> Vector3:
        return cls(x=float(v[0]), y=float(v[1]), z=float(v[2]))


class Quaternion(BaseModel):
    """A rotation: of unit norm, since consumers read the yaw off the components without normalising."""

    model_config = ConfigDict(frozen=True)

    x: Finite = 0.0
    y: Finite = 0.0
    z: Finite = 0.0
    w: Finite = 1.0

    @model_validator(mode="after")
    def _unit(self) -> Quaternion:
        norm2 = self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w
        if abs(norm2 - 1.0) > UNIT_TOLERANCE:
            raise ValueError(f"quaternion norm {norm2**0.5:.6g} is not 1 (squared within {UNIT_TOLERANCE})")
        return self


class Pose(BaseModel):
    """A rigid transform: the pose of a child frame in a parent frame."""

    model_config = ConfigDict(frozen=True)

    position: Vector3 = Vector3()
    orientation: Quaternion = Quaternion()

    def matrix(self) -> np.ndarray:
        q = self.orientation
        t = np.eye(4)
        t[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        t[:3, 3] = self.position.array()
        return t

    @property
    def yaw(self) -> float:
        q = self.orientation
        return float(np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)))

    @classmethod
    def from_matrix(cls, t: np.ndarray) -> Pose:
        x, y, z, w = Rotation.from_matrix(t[:3, :3]).as_quat()
        return cls(position=Vector3.of(t[:3, 3]), orientation=Quaternion(x=x, y=y, z=z, w=w))

    @classmethod
    def planar(cls, x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> Pose:
        return cls(
            position=Vector3(x=x, y=y, z=z),
            orientation=Quaternion(z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2))),
        )
