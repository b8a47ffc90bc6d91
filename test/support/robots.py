"""The robots the kinematics tests run on: the paper's (MODEL.md: l4 = l5 = l6 = 1 m) and
one with unequal links, so no formula can lean on l5 == l6."""

from __future__ import annotations

import pytest

from mobman_ros.core.robot import RobotParams

ROBOT = RobotParams()
UNEQUAL = RobotParams(upper_arm_length=1.3, forearm_length=0.7, column_length=0.8)

# Parametrises a test's ``robot`` argument over both.
each_robot = pytest.mark.parametrize("robot", [ROBOT, UNEQUAL], ids=["default", "unequal-links"])
