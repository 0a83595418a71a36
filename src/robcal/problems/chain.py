"""The robot side of every problem: its geometry plus any blocks that bend its joints or
stretch its lengths.

A :class:`Chain` is the robot and a tuple of blocks: :class:`JointBlock` s change the joint
angles the geometry sees, ``q_eff = q + dq(q, values, pose data)`` (joint compliance under
gravity, transmission errors); :class:`LengthBlock` s scale every length of the arm (the MDH
``a`` and ``d`` and the tool point) by ``1 + s`` per pose (thermal expansion). The chain's
part of a full parameter vector is the robot's geometric parameters followed by each block's
own; every problem class evaluates tool points and their Jacobians through the chain, so a new
block needs one module (its records, its deflection or stretch and its derivative) and one
:func:`register_joint_block` line (both kinds share the registry), and every problem,
estimator and the identifiability analysis handle it unchanged.

A block's Jacobian columns follow from the geometry's: turning joint ``j`` by ``dq_j`` moves the
tool point as ``theta[j]`` does, so ``d point / d v = sum_j (d point / d theta[j]) d dq_j / d v``.

A length block's effect is exact, not linearized: the tool point in frame 0 is homogeneous of
degree one in the lengths ``a``, ``d`` and ``tool`` (the angles do not change), so scaling them
all by ``1 + s`` scales that point by ``1 + s``, and in the world frame::

    p_s = t + (1 + s) (p - t),        t = base.x/y/z (the robot's placement, not a link)

Hence ``d p_s / d x = (1 + s) d p / d x`` for every geometric and joint-block column except the
base translation's (the identity, unchanged), and ``d p_s / d v = (p - t) d s / d v``; the
orientation of a 6D pose does not change. Euler's theorem makes this the first-order form
``p + J_lengths L s`` with no remainder.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, cast, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.kinematics import ManyRobots, tool_point_jacobian, tool_points, tool_pose_jacobian
from robcal.parameters import Parameter
from robcal.robot import Robot, geometry_layout

FloatArray = NDArray[np.float64]
PoseData = Mapping[str, NDArray[Any]]


@runtime_checkable
class JointBlock(Protocol):
    """Parameters that add ``dq`` (rad) to the joint angles before the geometry is evaluated."""

    #: The name users select it by (e.g. ``--extras NAME``).
    name: str

    def parameters(self, robot: Robot) -> list[Parameter]:
        """The block's records for ``robot``, in the order of :meth:`to_vector`."""
        ...

    def to_vector(self) -> FloatArray:
        """The block's values."""
        ...

    def with_vector(self, v: ArrayLike) -> Any:
        """The same block with values ``v``."""
        ...

    def deflection(
        self, robot: Robot, q: FloatArray, pose_data: PoseData
    ) -> tuple[FloatArray, FloatArray]:
        """``dq`` (n_poses, n_joints), rad, and ``d dq / d values`` (n_poses, n_joints, n_own)."""
        ...

    def deflection_many(
        self, robot: Robot, q: FloatArray, values: FloatArray, pose_data: PoseData
    ) -> FloatArray:
        """``dq`` for many value sets ``values`` (n_sets, n_own): (n_sets, n_poses, n_joints)."""
        ...


@runtime_checkable
class LengthBlock(Protocol):
    """Parameters that scale every length of the arm (``a``, ``d``, ``tool``) by ``1 + s``
    per pose: see the module notes. Registered and selected as a joint block is."""

    #: The name users select it by (e.g. ``--extras NAME``).
    name: str

    def parameters(self, robot: Robot) -> list[Parameter]:
        """The block's records for ``robot``, in the order of :meth:`to_vector`."""
        ...

    def to_vector(self) -> FloatArray:
        """The block's values."""
        ...

    def with_vector(self, v: ArrayLike) -> Any:
        """The same block with values ``v``."""
        ...

    def stretch(self, n_poses: int, pose_data: PoseData) -> tuple[FloatArray, FloatArray]:
        """``s`` (n_poses,), the relative change of every length, and ``d s / d values``
        (n_poses, n_own)."""
        ...

    def stretch_many(self, n_poses: int, values: FloatArray, pose_data: PoseData) -> FloatArray:
        """``s`` for many value sets ``values`` (n_sets, n_own): (n_sets, n_poses)."""
        ...


def stretches(block: object) -> bool:
    """Whether ``block`` scales the lengths (a :class:`LengthBlock`) rather than the joints."""
    return hasattr(block, "stretch")


#: Joint blocks by name: a factory giving the block with zero values for a robot (and, for a
#: block that takes one, the text after a colon: ``harmonics:3``).
JOINT_BLOCKS: dict[str, Callable[..., JointBlock]] = {}


def register_joint_block(name: str, factory: Callable[..., Any]) -> None:
    """Make a joint block available by ``name`` (one line per block)."""
    JOINT_BLOCKS[name] = factory


def joint_block(name: str, robot: Robot) -> JointBlock:
    """The registered block ``name`` (or ``name:ARGUMENT``) for ``robot``, with zero values."""
    head, sep, arg = name.partition(":")
    if head not in JOINT_BLOCKS:
        known = ", ".join(JOINT_BLOCKS) or "none registered"
        raise InputError(f"unknown joint block {name!r}; known: {known}")
    return JOINT_BLOCKS[head](robot, arg) if sep else JOINT_BLOCKS[head](robot)


def _rows(data: PoseData, idx: NDArray[np.intp]) -> dict[str, NDArray[Any]]:
    return {k: np.asarray(v)[idx] for k, v in data.items()}


class Chain:
    """A robot and its joint blocks, evaluated at configurations.

    Parameters
    ----------
    robot : Robot
        Reference geometry.
    blocks : sequence of JointBlock
        Reference joint blocks (their values are part of the chain's parameters).
    pose_data : mapping of str to array, optional
        Per-pose quantities the blocks need (e.g. a payload per pose), each with the poses
        along its first axis.
    """

    def __init__(
        self, robot: Robot, blocks: Sequence[JointBlock] = (), pose_data: PoseData | None = None
    ) -> None:
        self.robot = robot
        self.blocks = tuple(blocks)
        self.pose_data: dict[str, NDArray[Any]] = dict(pose_data or {})
        self._sizes = [b.to_vector().size for b in self.blocks]

    # --- parameters ---------------------------------------------------------------------------
    def parameters(self) -> list[Parameter]:
        """The robot's records, then each block's."""
        return self.robot.parameters() + [r for b in self.blocks for r in b.parameters(self.robot)]

    @property
    def n_parameters(self) -> int:
        """Length of the chain's part of a full vector."""
        return self.robot.n_parameters + sum(self._sizes)

    def split(self, x: ArrayLike) -> tuple[Robot, tuple[JointBlock, ...]]:
        """The robot and the blocks described by the chain's part ``x`` of a full vector."""
        v = np.asarray(x, dtype=np.float64)
        k = self.robot.n_parameters
        blocks, start = [], k
        for b, size in zip(self.blocks, self._sizes, strict=True):
            blocks.append(b.with_vector(v[start : start + size]))
            start += size
        return self.robot.with_vector(v[:k]), tuple(blocks)

    def with_poses(self, idx: ArrayLike) -> Chain:
        """The same chain with the pose data of the poses ``idx`` only."""
        return Chain(self.robot, self.blocks, _rows(self.pose_data, np.asarray(idx)))

    # --- evaluation ---------------------------------------------------------------------------
    def _effective(
        self, robot: Robot, blocks: tuple[JointBlock, ...], q: FloatArray, data: PoseData
    ) -> tuple[FloatArray, list[FloatArray | None], FloatArray | None]:
        """The joints the geometry sees, each block's derivative (``d dq / d v`` of a joint
        block, ``d s / d v`` of a length block) and the lengths' relative change ``s`` (None
        without a length block)."""
        q_eff = np.array(q, dtype=np.float64)
        derivs: list[FloatArray | None] = []
        s: FloatArray | None = None
        for b in blocks:
            if stretches(b):
                ds, dds = cast(LengthBlock, b).stretch(q_eff.shape[0], data)
                s = ds if s is None else s + ds
                derivs.append(dds)
                continue
            dq, ddq = b.deflection(robot, q, data)
            q_eff += dq
            derivs.append(ddq)
        return q_eff, derivs, s

    def _data(self, q: FloatArray, pose_data: PoseData | None) -> PoseData:
        data = self.pose_data if pose_data is None else pose_data
        bad = [k for k, v in data.items() if np.asarray(v).shape[0] != q.shape[0]]
        if bad and self.blocks:
            raise InputError(f"pose data {bad} do not have one row per configuration")
        return data

    def points(self, x: ArrayLike, q: FloatArray, pose_data: PoseData | None = None) -> FloatArray:
        """Tool points (n_poses, 3), mm, of the chain ``x`` at ``q``."""
        robot, blocks = self.split(x)
        if not blocks:
            return tool_points(robot, q)
        q_eff, _, s = self._effective(robot, blocks, q, self._data(q, pose_data))
        p = tool_points(robot, q_eff)
        return p if s is None else _stretched(p, robot.base[:3], s)

    def _block_columns(
        self,
        robot: Robot,
        J: FloatArray,
        derivs: list[FloatArray | None],
        s: FloatArray | None,
        arm: FloatArray | None,
    ) -> FloatArray:
        """The geometric columns ``J`` (n, c, k) and each block's; with a stretch ``s``, all
        but the base translation's and the length blocks' scaled by ``1 + s``. ``arm``: the
        point's own lever from the base, ``p - t`` (n, c), for a length block's column (None:
        the block moves nothing, as an orientation)."""
        theta = J[:, :, geometry_layout(robot.n_joints)["theta"]]
        cols = [J]
        for b, d in zip(self.blocks, derivs, strict=True):
            assert d is not None
            if stretches(b):
                cols.append(np.zeros((*J.shape[:2], d.shape[1])) if arm is None else
                            arm[:, :, None] * d[:, None, :])  # fmt: skip
            else:
                cols.append(np.einsum("ncj,njm->ncm", theta, d))
        out = np.concatenate(cols, axis=2)
        if s is None or arm is None:
            return out
        k = robot.n_parameters
        sizes = zip(self.blocks, self._sizes, strict=True)
        own = np.concatenate([np.full(size, stretches(b)) for b, size in sizes])
        scaled = np.concatenate([np.ones(k, dtype=bool), ~own])
        scaled[geometry_layout(robot.n_joints)["base"].start + np.arange(3)] = False
        out[:, :, scaled] *= (1.0 + s)[:, None, None]
        return out

    def points_and_jacobian(self, x: ArrayLike, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tool points (n_poses, 3) and their Jacobian for the chain's parameters
        (n_poses, 3, n_parameters), at the problem's own configurations ``q``."""
        robot, blocks = self.split(x)
        if not blocks:
            return tool_point_jacobian(robot, q)
        q_eff, derivs, s = self._effective(robot, blocks, q, self._data(q, None))
        p, J = tool_point_jacobian(robot, q_eff)
        t = robot.base[:3]
        cols = self._block_columns(robot, J, derivs, s, p - t)
        return (p if s is None else _stretched(p, t, s)), cols

    def pose_and_jacobian(
        self, x: ArrayLike, q: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """As :func:`robcal.kinematics.tool_pose_jacobian`, with the blocks' columns appended
        (a stretch moves the point, never the orientation)."""
        robot, blocks = self.split(x)
        if not blocks:
            return tool_pose_jacobian(robot, q)
        q_eff, derivs, s = self._effective(robot, blocks, q, self._data(q, None))
        p, R, Jp, Ja = tool_pose_jacobian(robot, q_eff)
        t = robot.base[:3]
        Jp_all = self._block_columns(robot, Jp, derivs, s, p - t)
        Ja_all = self._block_columns(robot, Ja, derivs, None, None)
        return (p if s is None else _stretched(p, t, s)), R, Jp_all, Ja_all

    def many(self, X: FloatArray) -> ManyChains:
        """Many chain vectors (n_sets, n_parameters), prepared once for particles."""
        return ManyChains(self, X)


class ManyChains:
    """Tool points of many chain vectors at rows of the problem's configurations."""

    def __init__(self, chain: Chain, X: FloatArray) -> None:
        k = chain.robot.n_parameters
        self._chain = chain
        self._robots = ManyRobots(X[:, :k], chain.robot.n_joints)
        self._own = []
        self._base = X[:, geometry_layout(chain.robot.n_joints)["base"]][:, :3]
        start = k
        for size in chain._sizes:
            self._own.append(np.ascontiguousarray(X[:, start : start + size]))
            start += size

    def tool_points(self, q: FloatArray, poses: NDArray[np.intp]) -> FloatArray:
        """Tool points (n_sets, len(poses), 3) at ``q[poses]`` of the problem's configurations."""
        qp = q[poses]
        if not self._chain.blocks:
            return self._robots.tool_points(qp)
        data = _rows(self._chain.pose_data, poses)
        q_eff = np.broadcast_to(qp, (self._robots.n_robots, *qp.shape)).copy()
        s = None
        for b, own in zip(self._chain.blocks, self._own, strict=True):
            if stretches(b):
                more = cast(LengthBlock, b).stretch_many(qp.shape[0], own, data)
                s = more if s is None else s + more
            else:
                q_eff += b.deflection_many(self._chain.robot, qp, own, data)
        p = self._robots.tool_points(q_eff)
        if s is None:
            return p
        t = self._base[:, None, :]
        return np.asarray(t + (1.0 + s)[:, :, None] * (p - t))


def _stretched(p: FloatArray, t: FloatArray, s: FloatArray) -> FloatArray:
    """Tool points ``p`` (n, 3) of an arm whose every length is ``1 + s`` (n,) times longer:
    ``t + (1 + s) (p - t)``, ``t`` the base translation (see the module notes)."""
    return np.asarray(t + (1.0 + s)[:, None] * (p - t))
