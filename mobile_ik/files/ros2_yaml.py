"""A motion as ROS 2 messages in YAML: the arm's ``trajectory_msgs/msg/JointTrajectory`` and the
base's commanded twists, ``geometry_msgs/msg/TwistStamped``, one a sample.

The file (``mobile-ik export --format ros2-yaml``) is one YAML mapping, written by PyYAML (the
YAML library ROS 2's own command-line tools use; extra ``ros``)::

    format: mobile_ik.ros2/1
    problem: ...
    duration: D          # seconds
    time_law: rest
    joint_trajectory:    # trajectory_msgs/msg/JointTrajectory
      header: {stamp: {sec: 0, nanosec: 0}, frame_id: ''}
      joint_names: [x1, x2, x3]         # the URDF's
      points:                           # trajectory_msgs/msg/JointTrajectoryPoint
      - positions: [...]
        velocities: [...]
        accelerations: [...]
        effort: []
        time_from_start: {sec: 0, nanosec: 0}   # builtin_interfaces/msg/Duration
    base_twist:          # geometry_msgs/msg/TwistStamped, stamped from t = 0
    - header: {stamp: {sec: 0, nanosec: 0}, frame_id: base_link}
      twist: {linear: {x: forward, y: lateral, z: 0.0}, angular: {x: 0.0, y: 0.0, z: yaw_rate}}

Each of ``joint_trajectory`` and an entry of ``base_twist`` is a message as written: ``ros2 topic
pub /arm_controller/joint_trajectory trajectory_msgs/msg/JointTrajectory "$(yq .joint_trajectory
motion.yaml)"``.  The twist is the platform pose's velocity in its own axes (the pose the arm
is mounted on, ``frame_id: base_link``); its stamps are times from the motion's start (add the
start time when publishing).  Times are split into whole seconds and nanoseconds (rounded to
the nearest nanosecond).  Numbers are written so that they read back bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..motion import Motion

__all__ = ["ROS2_FORMAT", "ros2_dict", "ros2_yaml", "stamp"]

ROS2_FORMAT = "mobile_ik.ros2/1"
#: The frame of the base twists (the platform pose's).
BASE_FRAME = "base_link"


def stamp(seconds: float) -> dict[str, int]:
    """``builtin_interfaces`` time: whole seconds and nanoseconds (0 … 999,999,999)."""
    total = round(float(seconds) * 1e9)
    sec, nanosec = divmod(total, 1_000_000_000)
    return {"sec": int(sec), "nanosec": int(nanosec)}


def ros2_dict(motion: Motion) -> dict[str, Any]:
    """The messages of a motion as plain data (see the module docstring).

    Raises:
        ValueError: a motion without rates (read from a file written before time laws).
    """
    if motion.joint_rates is None or motion.joint_accelerations is None or motion.twist is None:
        raise ValueError("the motion has no rates (a file written before time laws): export it anew")
    points = [
        {
            "positions": _floats(motion.x[k]),
            "velocities": _floats(motion.joint_rates[k]),
            "accelerations": _floats(motion.joint_accelerations[k]),
            "effort": [],
            "time_from_start": stamp(motion.t[k]),
        }
        for k in range(motion.samples)
    ]
    twists = [
        {
            "header": {"stamp": stamp(motion.t[k]), "frame_id": BASE_FRAME},
            "twist": {
                "linear": {"x": float(forward), "y": float(lateral), "z": 0.0},
                "angular": {"x": 0.0, "y": 0.0, "z": float(turn)},
            },
        }
        for k, (forward, lateral, turn) in enumerate(motion.twist)
    ]
    return {
        "format": ROS2_FORMAT,
        "problem": motion.source,
        "duration": motion.duration,
        "time_law": motion.time_law,
        "joint_trajectory": {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(motion.joint_names),
            "points": points,
        },
        "base_twist": twists,
    }


def ros2_yaml(motion: Motion) -> str:
    """The YAML text of :func:`ros2_dict` (PyYAML's safe dumper, libyaml's where installed)."""
    import yaml  # the extra "ros"

    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    header = f"# mobile_ik motion as ROS 2 messages, format {ROS2_FORMAT}\n"
    text: str = yaml.dump(
        ros2_dict(motion),
        Dumper=dumper,
        sort_keys=False,
        allow_unicode=False,
        default_flow_style=None,
        width=1000,
    )
    return header + text


def _floats(row: np.ndarray) -> list[float]:
    return [float(v) for v in row]
