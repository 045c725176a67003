"""The reference a position controller tracks at one instant (world frame ENU, REP 103).

What ``trajectory_node`` publishes on ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, one
point) and what every position controller reads: the same feed-forward for all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Reference:
    pos_m: Vec3  #: position (m), world
    vel_m_s: Vec3  #: velocity (m/s), world
    acc_m_s2: Vec3  #: acceleration (m/s^2), world
    yaw_rad: float = 0.0  #: heading psi_d (rad)
    yaw_rate_rad_s: float = 0.0  #: its rate (rad/s)
