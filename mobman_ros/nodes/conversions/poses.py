"""Orientation and body twists (``geometry_msgs/Quaternion``, ``Twist``).

Angles rad; a heading (yaw) is the rotation about z of the platform's x axis. A body twist
is ``[v, lateral, yaw rate]`` (m/s, m/s, rad/s) in the platform frame ``base_link``: x along
the heading, y to the left.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Quaternion, Twist, Vector3


def yaw_quaternion(yaw: float) -> Quaternion:
    """Rotation by ``yaw`` (rad) about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def quaternion_yaw(q: Quaternion) -> float:
    """Yaw (rad, in (-pi, pi]) of a quaternion: the heading of its rotated x axis."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def yaw_pitch_quaternion(yaw: float, elevation: float) -> Quaternion:
    """Rotation whose x axis has heading ``yaw`` and points ``elevation`` above horizontal
    (both rad)."""
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    cp, sp = math.cos(-elevation / 2.0), math.sin(-elevation / 2.0)  # pitch about y
    return Quaternion(x=-sy * sp, y=cy * sp, z=sy * cp, w=cy * cp)


def twist_msg(values: np.ndarray) -> Twist:
    """A planar ``Twist`` of ``[v, lateral, yaw rate]`` (3,) [m/s, m/s, rad/s]."""
    return Twist(
        linear=Vector3(x=float(values[0]), y=float(values[1]), z=0.0),
        angular=Vector3(x=0.0, y=0.0, z=float(values[2])),
    )


def twist_values(twist: Twist) -> list[float]:
    """``[v, lateral, yaw rate]`` of a planar ``Twist`` (linear x, y and angular z)."""
    return [twist.linear.x, twist.linear.y, twist.angular.z]
