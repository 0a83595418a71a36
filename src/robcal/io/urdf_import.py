"""Robots from URDF: a serial chain of revolute joints converted to MDH (with Hayati's beta).

The URDF is read with the standard library (no ROS needed): links, joints, ``<origin xyz rpy>``
and ``<axis>``. From the root link the chain follows the joints to the last revolute joint;
fixed joints are folded into their neighbours, and everything after the last revolute joint
becomes the tool point (``tip`` names the link to end at; default: the deepest link).

The conversion places MDH frames on the joint axes at the zero configuration (Khalil and
Kleinfinger's construction): ``z[i]`` along axis ``i`` (its URDF direction, so that joint angles
keep their sign), ``x[i]`` along the common normal from axis ``i`` to axis ``i+1``. For parallel
axes the normal is taken through the previous frame's origin, and the offset lands in ``d``; for
intersecting axes ``a = 0`` and ``x = z[i] x z[i+1]``. Frame 0 is frame 1 at zero, so
``alpha[0] = a[0] = d[1] = 0`` and the pose of axis 1 goes into the base transform. Exactly
parallel axes get ``beta = 0``; ``beta`` is there to be identified.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from robcal.errors import RobotFileError
from robcal.kinematics import rpy_from_matrix, rpy_matrix
from robcal.robot import REACH_MM, Robot

FloatArray = NDArray[np.float64]
PARALLEL_TOL = 1e-9


def _floats(text: str | None, n: int, where: str) -> FloatArray:
    if text is None:
        return np.zeros(n)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        raise RobotFileError(f"{where}: expected {n} numbers, got {text!r}") from None
    if values.size != n:
        raise RobotFileError(f"{where}: expected {n} numbers, got {text!r}")
    return values


def _origin(joint: ET.Element, where: str) -> FloatArray:
    T = np.eye(4)
    o = joint.find("origin")
    if o is not None:
        T[:3, :3] = rpy_matrix(*_floats(o.get("rpy"), 3, f"{where} origin rpy"))
        T[:3, 3] = _floats(o.get("xyz"), 3, f"{where} origin xyz") * 1000.0  # m -> mm
    return T


def _chain(root: ET.Element, where: str, tip: str | None) -> list[ET.Element]:
    joints = root.findall("joint")
    by_parent: dict[str, list[ET.Element]] = {}
    children = set()
    for j in joints:
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise RobotFileError(f"{where}: joint {j.get('name')!r} needs a parent and a child")
        by_parent.setdefault(parent.get("link", ""), []).append(j)
        children.add(child.get("link", ""))
    roots = [link.get("name", "") for link in root.findall("link")
             if link.get("name") not in children]  # fmt: skip
    if len(roots) != 1:
        raise RobotFileError(f"{where}: expected one root link, found {roots}")
    chain: list[ET.Element] = []
    link = roots[0]
    while link in by_parent and link != tip:
        nxt = by_parent[link]
        if len(nxt) > 1:
            raise RobotFileError(f"{where}: link {link!r} branches; robcal needs a serial chain")
        chain.append(nxt[0])
        child = nxt[0].find("child")
        assert child is not None
        link = child.get("link", "")
    if tip is not None and link != tip:
        raise RobotFileError(f"{where}: link {tip!r} is not on the chain")
    return chain


def _common_normal(
    p1: FloatArray, z1: FloatArray, p2: FloatArray, z2: FloatArray, o_prev: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Feet of the common normal of lines (p1, z1) and (p2, z2), and its unit direction.

    Parallel lines: the normal through ``o_prev`` projected on line 1. Intersecting:
    ``z1 x z2``.
    """
    c = np.cross(z1, z2)
    if np.linalg.norm(c) < PARALLEL_TOL:
        foot1 = p1 + np.dot(o_prev - p1, z1) * z1  # where the previous normal meets line 1
        foot2 = p2 + np.dot(foot1 - p2, z2) * z2
    else:
        w = p1 - p2
        b = np.dot(z1, z2)
        denom = 1.0 - b * b
        s = (b * np.dot(z2, w) - np.dot(z1, w)) / denom
        t = (np.dot(z2, w) - b * np.dot(z1, w)) / denom
        foot1, foot2 = p1 + s * z1, p2 + t * z2
    gap = foot2 - foot1
    if np.linalg.norm(gap) > 1e-9:
        x = gap / np.linalg.norm(gap)
    elif np.linalg.norm(c) >= PARALLEL_TOL:
        x = c / np.linalg.norm(c)
    else:  # coincident axes: any perpendicular
        x = np.cross(z1, [1.0, 0.0, 0.0] if abs(z1[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
    return foot1, foot2, x


def _angle(u: FloatArray, v: FloatArray, axis: FloatArray) -> float:
    """Signed angle from ``u`` to ``v`` about ``axis`` (all unit, u and v perpendicular to it)."""
    return math.atan2(float(np.dot(np.cross(u, v), axis)), float(np.dot(u, v)))


class _ZeroPose(NamedTuple):
    """The revolute joints of a chain at ``q = 0``, in world coordinates (mm, rad)."""

    axes: list[FloatArray]
    """Unit axis direction of each joint, shape (3,) each."""
    points: list[FloatArray]
    """A point on each axis (the joint's URDF origin), mm, shape (3,) each."""
    lows: list[float]
    """Lower joint limits (rad)."""
    highs: list[float]
    """Upper joint limits (rad)."""
    names: list[str]
    """Joint names."""
    tool_world: FloatArray
    """Origin of the chain's last link (the tool point), mm, shape (3,)."""


def _parse(path: str | Path, where: str) -> ET.Element:
    """The root element of the URDF file at ``path``; ``where`` names it in errors."""
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotFileError(f"{where}: cannot read the URDF ({exc})") from None


def _joint_axis(joint: ET.Element, T: FloatArray, where: str) -> FloatArray:
    """World direction, shape (3,), of ``joint``'s unit ``<axis>`` (default x) under pose ``T``.

    ``T`` (4, 4) is the world pose of the joint frame at ``q = 0``.
    """
    ax = joint.find("axis")
    local = _floats(ax.get("xyz") if ax is not None else "1 0 0", 3, f"{where} axis")
    if np.linalg.norm(local) == 0:
        raise RobotFileError(f"{where}: joint {joint.get('name')!r} has a zero axis")
    return T[:3, :3] @ (local / np.linalg.norm(local))


def _joint_limits(joint: ET.Element, kind: str | None) -> tuple[float, float]:
    """Lower and upper limit (rad) of a revolute joint; +-pi if absent or ``continuous``."""
    lim = joint.find("limit")
    lo = float(lim.get("lower", -math.pi)) if lim is not None and kind == "revolute" else -math.pi
    hi = float(lim.get("upper", math.pi)) if lim is not None and kind == "revolute" else math.pi
    return lo, hi


def _no_mimic(joint: ET.Element, where: str) -> None:
    """Refuse a joint of the chain that mimics another (``<mimic joint=... multiplier=...>``):
    robcal moves and calibrates every joint on its own, so reading it as independent would
    calibrate a robot that cannot move that way, and dropping it would lose the coupling."""
    mimic = joint.find("mimic")
    if mimic is None:
        return
    leader = mimic.get("joint", "?")
    factor, offset = mimic.get("multiplier", "1"), mimic.get("offset", "0")
    raise RobotFileError(
        f"{where}: joint {joint.get('name')!r} of the chain mimics joint {leader!r} (multiplier "
        f"{factor}, offset {offset}); robcal models every joint of a chain as driven on its own, "
        "so it cannot calibrate a coupled one: describe the robot without the <mimic> joint "
        "(a robot YAML file, or a URDF whose chain has only independent joints)"
    )


def _zero_pose(chain: list[ET.Element], where: str) -> _ZeroPose:
    """Walk ``chain`` at ``q = 0``: the revolute joints' axes, limits and names, and the tip.

    Raises
    ------
    RobotFileError
        If a joint is neither fixed, revolute nor continuous, has a zero axis, or mimics another.
    """
    T = np.eye(4)  # world frame of the current link at q = 0
    axes: list[FloatArray] = []
    points: list[FloatArray] = []
    lows: list[float] = []
    highs: list[float] = []
    names: list[str] = []
    for joint in chain:
        T = T @ _origin(joint, f"{where} joint {joint.get('name')!r}")
        kind = joint.get("type")
        if kind == "fixed":
            continue
        if kind not in ("revolute", "continuous"):
            raise RobotFileError(f"{where}: joint {joint.get('name')!r} is {kind}; robcal "
                                 "handles revolute chains")  # fmt: skip
        _no_mimic(joint, where)
        axes.append(_joint_axis(joint, T, where))
        points.append(T[:3, 3].copy())
        lo, hi = _joint_limits(joint, kind)
        lows.append(lo)
        highs.append(hi)
        names.append(joint.get("name", f"j{len(names) + 1}"))
        # Rotating about the axis is the joint itself: the frame continues un-rotated at q = 0.
    return _ZeroPose(axes, points, lows, highs, names, T[:3, 3])


def _last_x(z: FloatArray, x_prev: FloatArray | None) -> FloatArray:
    """Unit ``x`` (3,) of the last frame: ``x_prev`` made perpendicular to ``z``, else any."""
    xi: FloatArray = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    if x_prev is not None:
        proj = x_prev - np.dot(x_prev, z) * z
        if np.linalg.norm(proj) > 1e-6:
            xi = proj
    return xi / np.linalg.norm(xi)


def _axis_frames(
    points: list[FloatArray], z: list[FloatArray]
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Origins and ``x`` axes of the MDH frames on the joint axes (``x[i]`` along the normal).

    Parameters
    ----------
    points, z : lists of n arrays of shape (3,)
        A point (mm) on each axis and its unit direction.

    Returns
    -------
    o, x : lists of n arrays of shape (3,)
        Frame origins (mm) and unit ``x`` axes.
    """
    n = len(z)
    o: list[FloatArray] = []
    x: list[FloatArray] = []
    o_prev = points[0]
    for i in range(n):
        if i + 1 < n:
            foot_i, _, xi = _common_normal(points[i], z[i], points[i + 1], z[i + 1], o_prev)
        else:  # last joint: any x perpendicular to z, through the previous foot
            foot_i = points[i] + np.dot(o_prev - points[i], z[i]) * z[i] if i else points[i]
            xi = _last_x(z[i], x[i - 1] if i > 0 else None)
        o.append(foot_i)
        x.append(xi)
        o_prev = foot_i
    return o, x


def _mdh_parameters(
    z: list[FloatArray], o: list[FloatArray], x: list[FloatArray]
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """MDH ``alpha, a, theta, d`` (rad, mm; shape (n,) each) between consecutive axis frames.

    Entry 0 of each is zero: frame 0 is frame 1 at zero.
    """
    n = len(z)
    alpha, a, theta, d = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(1, n):
        alpha[i] = _angle(z[i - 1], z[i], x[i - 1])
        # x[i-1] meets axis i at o[i-1] + a x[i-1]
        meet = o[i - 1] + np.dot(o[i] - o[i - 1], x[i - 1]) * x[i - 1]
        a[i] = float(np.dot(meet - o[i - 1], x[i - 1]))
        d[i] = float(np.dot(o[i] - meet, z[i]))
        theta[i] = _angle(x[i - 1], x[i], z[i])
    return alpha, a, theta, d


def _frame_rotation(x: FloatArray, z: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) with columns ``x``, ``z x x`` and ``z``."""
    return np.column_stack([x, np.cross(z, x), z])


def robot_from_urdf(path: str | Path, name: str | None = None, tip: str | None = None) -> Robot:
    """The MDH robot of a URDF serial chain (revolute and fixed joints), lengths in mm.

    Parameters
    ----------
    path : URDF file
    name : str, optional
        Robot name (default: the URDF's).
    tip : str, optional
        The link whose origin is the tool point (default: the end of the chain).
    """
    where = str(path)
    root = _parse(path, where)
    pose = _zero_pose(_chain(root, where, tip), where)
    if not pose.axes:
        raise RobotFileError(f"{where}: no revolute joint on the chain")
    # Frames on the axes: x[i] along the common normal to axis i+1.
    z = [np.asarray(a) for a in pose.axes]
    o, x = _axis_frames(pose.points, z)
    alpha, a, theta, d = _mdh_parameters(z, o, x)
    rx, ry, rz = rpy_from_matrix(_frame_rotation(x[0], z[0]))
    base = np.array([*o[0], rx, ry, rz])
    tool = _frame_rotation(x[-1], z[-1]).T @ (pose.tool_world - o[-1])
    reach = float(np.sum(np.abs(a)) + np.sum(np.abs(d)) + np.linalg.norm(tool))
    if not REACH_MM[0] <= reach <= REACH_MM[1]:
        raise RobotFileError(
            f"{where}: reach {reach:.4g} mm is implausible for a robot (a robot reaches "
            f"{REACH_MM[0]:g} mm to {REACH_MM[1] / 1000:g} m); URDF lengths are metres, so the "
            "file's look like " + ("millimetres" if reach > REACH_MM[1] else "a wrong scale")
        )
    return Robot(
        name=name or root.get("name") or "urdf_robot",
        alpha=alpha,
        a=a,
        theta=theta,
        d=d,
        q_min=np.array(pose.lows),
        q_max=np.array(pose.highs),
        base=base,
        tool=tool,
        joint_names=tuple(pose.names),
        source=f"converted from URDF {where}",
    )
