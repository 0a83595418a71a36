"""URDF export of a robcal robot (e.g. a calibrated one) for ROS, pinocchio, MoveIt and friends.

The URDF holds the kinematic tree only (no inertia, visual or collision elements)::

    world --base_joint (fixed)--> link0 --j1 (revolute)--> link1 -- ... --> link<n>
          --flange_joint (fixed)--> flange --tool0_joint (fixed)--> tool0

``world`` is robcal's world frame, ``link0`` its frame 0 (reached through ``robot.base``),
``link<i>`` the MDH frame of joint ``i`` and ``flange`` the flange frame ``n`` (the same frame as
``link<n>``). ``tool0`` sits at the tool point ``robot.tool`` with the flange's orientation.

Revolute joint ``i`` has the origin ``Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(z, theta[i])
Trans(z, d[i])`` and turns about its own ``z`` axis. Because ``Trans(z, d)`` and ``Rot(z, q)``
commute, the URDF chain at joint values ``q`` equals robcal's MDH chain at the same ``q``: the
URDF joint variable is robcal's joint angle, offsets included, and the limits are copied as they
are.

URDF uses metres and radians; robcal's millimetres are divided by 1000. Numbers are written with
Python's shortest round-trip representation, so nothing is lost beyond the division.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np
from numpy.typing import ArrayLike

from robcal._version import __version__
from robcal.errors import InputError
from robcal.kinematics import rpy_from_matrix, rpy_matrix
from robcal.robot import Robot

__all__ = ["DEFAULT_EFFORT", "DEFAULT_VELOCITY", "robot_to_urdf", "rpy_from_matrix", "write_urdf"]

DEFAULT_EFFORT = 100.0
"""Placeholder ``<limit effort>`` of every joint (N m); robcal knows nothing about torques."""

DEFAULT_VELOCITY = 1.0
"""Placeholder ``<limit velocity>`` of every joint (rad/s); robcal knows nothing about speeds."""

MM_PER_M = 1000.0

"""Below this ``hypot(R[0, 0], R[1, 0]) = cos(pitch)`` an rpy extraction treats pitch as +-pi/2."""

_FIXED_NAMES = ("base_joint", "flange_joint", "tool0_joint", "world", "flange", "tool0")


def _num(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (and ``0.0`` for ``-0.0``)."""
    return repr(float(value) + 0.0)


def _vec(values: ArrayLike) -> str:
    return " ".join(_num(v) for v in np.asarray(values, dtype=np.float64).reshape(-1))


def _check_name(name: object, what: str, *, spaces: bool) -> str:
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{what} must be a non-empty string, got {name!r}")
    if name != name.strip():
        raise InputError(f"{what} {name!r} has leading or trailing white space")
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise InputError(f"{what} {name!r} holds a control character")
    if not spaces and any(c.isspace() for c in name):
        raise InputError(f"{what} {name!r} holds white space")
    return name


def _comment_text(text: str) -> str:
    """``text`` made safe inside an XML comment (no ``--``, no trailing ``-``)."""
    out = escape(text)
    while "--" in out:
        out = out.replace("--", "- -")
    return out + " " if out.endswith("-") else out


def _origin(xyz_mm: ArrayLike, rpy: ArrayLike) -> str:
    xyz_m = np.asarray(xyz_mm, dtype=np.float64) / MM_PER_M
    return f'<origin xyz="{_vec(xyz_m)}" rpy="{_vec(rpy)}"/>'


def _fixed(name: str, parent: str, child: str, origin: str) -> list[str]:
    return [
        f'  <joint name={quoteattr(name)} type="fixed">',
        f"    <parent link={quoteattr(parent)}/>",
        f"    <child link={quoteattr(child)}/>",
        f"    {origin}",
        "  </joint>",
    ]


def _check_joint_names(robot: Robot, name: str, links: list[str]) -> None:
    """Refuse joint names that are empty, hold white space, repeat or clash with ``links``.

    Parameters
    ----------
    robot : Robot
        The robot whose ``joint_names`` are checked.
    name : str
        The robot's (already checked) name, for the messages.
    links : list of str
        The generated link names ``link0`` .. ``link<n>``, reserved like :data:`_FIXED_NAMES`.

    Raises
    ------
    InputError
        On the first bad joint name.
    """
    reserved = set(_FIXED_NAMES) | set(links)
    seen: set[str] = set()
    for j, joint_name in enumerate(robot.joint_names):
        _check_name(joint_name, f"robot {name!r} joint {j + 1} name", spaces=False)
        if joint_name in reserved:
            raise InputError(
                f"robot {name!r} joint {j + 1} name {joint_name!r} clashes with a name the URDF "
                f"export uses ({', '.join(sorted(reserved))})"
            )
        if joint_name in seen:
            raise InputError(f"robot {name!r} joint name {joint_name!r} appears twice")
        seen.add(joint_name)


def _header(robot: Robot, name: str) -> list[str]:
    """The XML declaration, the provenance and convention comments and the ``<robot>`` tag."""
    return [
        '<?xml version="1.0" encoding="utf-8"?>',
        f"<!-- Generated by robcal {__version__} from robot {_comment_text(name)}"
        + (f" ({_comment_text(robot.source)})" if robot.source else "")
        + ". -->",
        "<!-- Convention: modified Denavit-Hartenberg (Craig). Joint i is reached from frame i-1 "
        "by Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(z, theta[i] + q[i]) Trans(z, d[i]); each "
        "revolute joint's origin is that transform at q[i] = 0 and it turns about its z axis, so "
        "the URDF joint values are robcal's joint angles. link0 is frame 0 (world from link0 = "
        "robcal base), flange is frame n, tool0 is the tool point with the flange orientation. "
        f"Units: m, rad. Limit effort ({_num(DEFAULT_EFFORT)}) and velocity "
        f"({_num(DEFAULT_VELOCITY)}) are placeholders. -->",
        f"<robot name={quoteattr(name)}>",
    ]


def _joint_origin(
    robot: Robot, j: int
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Origin of revolute joint ``j`` (0-based) in its parent link at zero joint angle.

    Parameters
    ----------
    robot : Robot
    j : int
        Joint index, 0 .. n-1.

    Returns
    -------
    xyz : tuple of 3 float
        Translation (mm) of ``Rot(x, alpha) Trans(x, a) Rot(y, beta) Rot(z, theta) Trans(z, d)``.
    rpy : tuple of 3 float
        Its rotation as URDF roll, pitch, yaw (rad).
    """
    alpha, theta = float(robot.alpha[j]), float(robot.theta[j])
    a, d, beta = float(robot.a[j]), float(robot.d[j]), float(robot.beta[j])
    # Rot(x, alpha) Trans(x, a) Rot(y, beta) Rot(z, theta) Trans(z, d):
    # rotation Rx Ry Rz, origin (a, 0, 0) + Rx Ry (0, 0, d)
    turn = rpy_matrix(alpha, 0.0, 0.0) @ rpy_matrix(0.0, beta, 0.0)
    xyz = (a + turn[0, 2] * d, turn[1, 2] * d, turn[2, 2] * d)
    if beta == 0.0:  # the exact products of the plain MDH joint, as robcal's kernels compute
        xyz = (a, -math.sin(alpha) * d, math.cos(alpha) * d)
    rpy = rpy_from_matrix(turn @ rpy_matrix(0.0, 0.0, theta))
    return xyz, rpy


def _revolute(robot: Robot, j: int, links: list[str]) -> list[str]:
    """The ``<joint type="revolute">`` element of joint ``j`` (0-based), from ``links[j]``."""
    xyz, rpy = _joint_origin(robot, j)
    return [
        f'  <joint name={quoteattr(robot.joint_names[j])} type="revolute">',
        f"    <parent link={quoteattr(links[j])}/>",
        f"    <child link={quoteattr(links[j + 1])}/>",
        f"    {_origin(xyz, rpy)}",
        '    <axis xyz="0 0 1"/>',
        f'    <limit lower="{_num(robot.q_min[j])}" upper="{_num(robot.q_max[j])}" '
        f'effort="{_num(DEFAULT_EFFORT)}" velocity="{_num(DEFAULT_VELOCITY)}"/>',
        "  </joint>",
    ]


def robot_to_urdf(robot: Robot, *, tool_frame: bool = True) -> str:
    """URDF text of the kinematic chain of ``robot`` (metres, radians).

    Parameters
    ----------
    robot : Robot
        The robot; its MDH parameters (rad, mm), base (mm, rad), tool point (mm) and joint limits
        (rad) are written.
    tool_frame : bool
        If true (default), add a ``tool0`` link at the tool point, oriented like the flange.

    Returns
    -------
    str
        A complete URDF document. Links ``world``, ``link0`` .. ``link<n>``, ``flange`` and
        (optionally) ``tool0``; revolute joints named ``robot.joint_names`` about their ``z``
        axes, whose variables are robcal's joint angles (rad). Lengths are in metres. The
        ``<limit>`` ``effort`` and ``velocity`` are placeholders (:data:`DEFAULT_EFFORT` N m,
        :data:`DEFAULT_VELOCITY` rad/s). No inertial, visual or collision elements are written.

    Raises
    ------
    InputError
        If ``robot`` is not a :class:`~robcal.robot.Robot`, its name is empty or unprintable, or
        a joint name is empty, holds white space, repeats or clashes with a generated name
        (``base_joint``, ``flange_joint``, ``tool0_joint``, ``world``, ``flange``, ``tool0``,
        ``link<k>``).
    """
    if not isinstance(robot, Robot):
        raise InputError(f"expected a robcal Robot, got {type(robot).__name__}")
    name = _check_name(robot.name, "robot name", spaces=True)
    n = robot.n_joints
    links = [f"link{k}" for k in range(n + 1)]
    _check_joint_names(robot, name, links)
    lines = _header(robot, name)
    all_links = ["world", *links, "flange"] + (["tool0"] if tool_frame else [])
    lines += [f"  <link name={quoteattr(link)}/>" for link in all_links]
    lines += _fixed("base_joint", "world", "link0", _origin(robot.base[:3], robot.base[3:]))
    for j in range(n):
        lines += _revolute(robot, j, links)
    lines += _fixed("flange_joint", links[n], "flange", _origin((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    if tool_frame:
        lines += _fixed("tool0_joint", "flange", "tool0", _origin(robot.tool, (0.0, 0.0, 0.0)))
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_urdf(robot: Robot, path: str | os.PathLike[str], *, tool_frame: bool = True) -> Path:
    """Write :func:`robot_to_urdf` of ``robot`` to ``path`` (UTF-8) and return the path.

    Parameters
    ----------
    robot : Robot
    path : str or path-like
        Destination file; its folder must exist. An existing file is replaced.
    tool_frame : bool
        Passed to :func:`robot_to_urdf`.

    Raises
    ------
    InputError
        If the robot cannot be exported or the file cannot be written.
    """
    text = robot_to_urdf(robot, tool_frame=tool_frame)
    out = Path(path)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{out}: cannot write URDF file: {exc.strerror or exc}") from exc
    return out
