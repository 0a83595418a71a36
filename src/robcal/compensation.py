"""Joint compensation: the joint commands that make the calibrated robot reach the nominal targets.

A controller that knows only the nominal model sends a joint program ``q`` and expects the tool
point (and the flange) where the nominal model puts them. The real robot, described by the
calibrated model, ends up somewhere else. Compensation solves, target by target, for the joint
commands at which the *calibrated* model reaches the nominal target:

* :func:`compensate_joints` takes joint programs. The target of a row is the nominal
  world-from-flange frame and tool point at that row; ``match="pose"`` (the default) asks for the
  same tool point *and* flange orientation (6 equations; for a 6R arm as many as joints, so the
  corrected program is unique near the original one), ``match="position"`` for the tool point
  only (3 equations; the damped steps then take the smallest joint change).
* :func:`compensate_positions` takes desired tool positions. It first finds a nominal solution
  (from ``q_start`` when given, else numerically from the middle of the joint ranges and a few
  other fixed starts), then corrects it on the calibrated model keeping the nominal solution's
  flange orientation: a 3-equation task for 6 joints has a 3-dimensional family of solutions, and
  holding the orientation the nominal program would have had makes it well posed and leaves the
  tool pointing the way the user's program expects.

Both solve with damped Gauss-Newton (Levenberg-Marquardt) steps, every iteration batched over all
targets. The unknowns are angles (rad); position residuals are divided by the robot's length scale
``L`` (the sum of its ``|a|``, ``|d|`` and the tool offset, mm), which makes position and
orientation rows dimensionless and comparable: a rotation of 1 rad moves a point at distance ``L``
by ``L`` mm.

Refusals. A target is *refused* (``ok`` False, ``reasons`` holds a sentence that starts with
``"target <label>: "``: 0-based rows, or the ``labels`` given) when

* it is out of reach: the iteration did not bring the residual below the tolerance (the reason
  gives the remaining error in mm, and in rad for the orientation);
* the solution lies outside the joint limits by more than :data:`LIMIT_SLACK` (the reason names
  the joint and its value in deg);
* the solution is singular: the smallest singular value of the scaled joint Jacobian (position rows
  divided by ``L``, orientation rows in rad/rad) is below :data:`SINGULAR_THRESHOLD`.

Refused rows keep their last iterate in ``q``; nothing is dropped.

Why ``SINGULAR_THRESHOLD = 0.02``. The scaled singular value is the smallest gain from joint motion
(rad) to task motion (rad, or mm per ``L`` mm), so near a singularity a task correction ``dx``
needs joint motion up to ``|dx| / sigma_min``, and errors of the calibrated model are amplified
the same way: the "correction" stops being a small adjustment of the user's program and becomes a
large joint motion whose size is dictated by model errors. Calibration corrections are of the
order of 1 mm and 0.05 deg, ``|dx| ~ 1e-3`` scaled, so ``sigma_min = 0.02`` (amplification 50)
allows joint corrections of a few hundredths of a rad. Measured on the ER20-C10 with the seed's
errors (1.5 mm RMS uncompensated) over 5000 programs drawn within the limits less 10 deg with
``|q5| >= 10 deg`` and ``q3 <= 70 deg``: solutions with ``sigma_min >= 0.02`` needed joint
corrections of at most 1 deg, those in [0.01, 0.02) up to 1.6 deg, [0.005, 0.01) up to 2.5 deg and
below 0.001 up to 27 deg. Over the full joint ranges of the four built-in robots, 16 to 26 % of
uniformly drawn programs fall below 0.02; the accepted ones needed at most 1.2 to 1.8 deg, while
below 0.01 the iteration sometimes jumped 120 to 240 deg onto another branch of the inverse
kinematics. Near the ER20-C10's wrist singularity (axes 4 and 6 aligned,
``q5 = 0``) ``sigma_min`` is about ``(0.11 to 0.43) |sin q5|`` (median 0.21), so the threshold
refuses programs within roughly 3 to 10 deg (typically 5.5 deg) of it; the shoulder (wrist centre
on axis 1) and elbow (``q3`` near 79.7 deg, arm stretched) singularities are refused likewise.
Pass ``singular_threshold`` to choose another value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import DataError, InputError
from robcal.kinematics import forward, tool_point_jacobian
from robcal.problems.compliance import bent
from robcal.robot import Robot
from robcal.rotations import rotation_log

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

Match = Literal["pose", "position"]

#: Smallest scale-free singular value of the joint Jacobian a solution may have (see the module
#: docstring for why 0.02).
SINGULAR_THRESHOLD = 0.02

#: Joint-limit slack (rad): a program sitting exactly on a limit must not be refused for a
#: round-off excursion of its corrected value.
LIMIT_SLACK = 1e-9

_LAMBDA0 = 1e-9  # initial damping; J J^T is dimensionless, its eigenvalues are sigma^2 >~ 4e-4
_LAMBDA_MIN = 1e-12  # keeps J J^T + lambda I invertible at an exact singularity
_LAMBDA_MAX = 1e8  # a row whose damping climbs this high has stalled


@dataclass(frozen=True, eq=False)
class Compensation:
    """Corrected joint commands for a batch of targets.

    Attributes
    ----------
    q : array of shape (n_targets, n_joints)
        Corrected joint commands (rad). For refused targets, the last iterate.
    predicted_error : array of shape (n_targets,)
        Distance between the calibrated model's tool point at ``q`` and the target tool point (mm).
    ok : array of shape (n_targets,), bool
        True if the target converged, is within the joint limits and is not singular.
    reasons : tuple of str, length n_targets
        ``""`` for accepted targets, else one sentence ``"target <label>: ..."`` (0-based rows,
        or the ``labels`` given) giving every cause of the refusal.
    iterations : array of shape (n_targets,), int
        Damped Gauss-Newton iterations used (for :func:`compensate_positions`, those of the
        nominal solution and of the correction together).
    predicted_rotation_error : array of shape (n_targets,)
        Angle between the calibrated model's flange orientation at ``q`` and the target
        orientation (rad). A residual of the solve for ``match="pose"``; for ``match="position"``
        the orientation is free and this says how much the correction turned the flange.
    min_singular_value : array of shape (n_targets,)
        Smallest scale-free singular value of the joint Jacobian at ``q`` on the calibrated model
        (the quantity compared with :data:`SINGULAR_THRESHOLD`).
    match : {"pose", "position"}
        What was matched.
    """

    q: FloatArray
    predicted_error: FloatArray
    ok: BoolArray
    reasons: tuple[str, ...]
    iterations: IntArray
    predicted_rotation_error: FloatArray
    min_singular_value: FloatArray
    match: Match = "pose"

    def __post_init__(self) -> None:
        for name in (
            "q",
            "predicted_error",
            "ok",
            "iterations",
            "predicted_rotation_error",
            "min_singular_value",
        ):
            getattr(self, name).setflags(write=False)

    @property
    def n_refused(self) -> int:
        """Number of refused targets."""
        return int(np.count_nonzero(~self.ok))


# --- kinematics in joint space ---------------------------------------------------------------


def length_scale(robot: Robot) -> float:
    """The length ``L`` that makes position rows dimensionless (mm).

    The sum of the robot's ``|a|``, ``|d|`` and the length of the tool offset: an upper bound of
    the reach, and the distance at which a rotation of 1 rad moves a point by ``L`` mm.
    """
    return float(np.sum(np.abs(robot.a)) + np.sum(np.abs(robot.d)) + np.linalg.norm(robot.tool))


def joint_jacobian(robot: Robot, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Tool points and the Jacobian of tool point and flange orientation with respect to joints.

    Parameters
    ----------
    robot : Robot
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).

    Returns
    -------
    points : array of shape (n_poses, 3)
        Tool points in the world frame (mm).
    jacobian : array of shape (n_poses, 6, n_joints)
        Rows 0-2: ``d point / d q`` (mm/rad). Rows 3-5: the world-frame angular velocity of the
        flange per unit joint rate, i.e. the unit axis ``z_i`` of each joint (rad/rad).

    Notes
    -----
    Read off the analytic parameter Jacobian of :func:`robcal.kinematics.tool_point_jacobian`
    rather than recomposed: ``q[i]`` adds to ``theta[i]``, so ``d point / d q[i]`` is its
    ``theta[i]`` column, ``z_i x (p - o_i)``; and ``d[i]`` moves the point along the joint axis,
    so its ``d[i]`` column is ``z_i``, the angular velocity axis of the revolute joint ``i``.
    """
    points, J = tool_point_jacobian(robot, q)
    n = robot.n_joints
    out = np.empty((points.shape[0], 6, n))
    out[:, :3] = J[:, :, 2 * n : 3 * n]
    out[:, 3:] = J[:, :, 3 * n : 4 * n]
    return points, out


def _flange_and_point(robot: Robot, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """World-from-flange rotations (n, 3, 3) and tool points (n, 3, mm) at commanded ``q``: a
    compliant robot's joints bend under gravity first (:func:`robcal.problems.compliance.bent`)."""
    T = forward(robot, bent(robot, q))
    R = T[:, :3, :3]
    p = T[:, :3, 3] + R @ robot.tool
    return np.ascontiguousarray(R), p


def _residuals(
    robot: Robot,
    q: FloatArray,
    p_target: FloatArray,
    R_target: FloatArray | None,
) -> tuple[FloatArray, FloatArray]:
    """Position residuals (n, 3, mm) and rotation-vector residuals (n, 3, rad) at ``q``.

    Both are target minus current; the rotation residual is the rotation vector of
    ``R_target R^T`` (world frame), zero when there is no orientation target.
    """
    R, p = _flange_and_point(robot, q)
    dp = p_target - p
    if R_target is None:
        return dp, np.zeros_like(dp)
    return dp, rotation_log(R_target @ np.swapaxes(R, 1, 2))


def _scaled(
    dp: FloatArray, dr: FloatArray, J: FloatArray, scale: float, pose: bool
) -> tuple[FloatArray, FloatArray]:
    """Stacked dimensionless residuals (n, m) and Jacobian (n, m, n_joints), m = 6 or 3."""
    if pose:
        r = np.concatenate([dp / scale, dr], axis=1)
        Js = np.concatenate([J[:, :3] / scale, J[:, 3:]], axis=1)
    else:
        r, Js = dp / scale, J[:, :3] / scale
    return r, Js


def _min_singular_value(robot: Robot, q: FloatArray, pose: bool) -> FloatArray:
    """Smallest singular value of the scaled joint Jacobian at ``q``, shape (n,)."""
    if q.shape[0] == 0:
        return np.empty(0)
    _, J = joint_jacobian(robot, bent(robot, q))
    zeros = np.zeros((q.shape[0], 3))
    _, Js = _scaled(zeros, zeros, J, length_scale(robot), pose)
    return np.asarray(np.linalg.svd(Js, compute_uv=False)[:, -1], dtype=np.float64)


@dataclass(frozen=True)
class _Solved:
    q: FloatArray
    position_error: FloatArray  # (n,) mm
    rotation_error: FloatArray  # (n,) rad
    converged: BoolArray
    iterations: IntArray


def _solve(
    robot: Robot,
    q0: FloatArray,
    p_target: FloatArray,
    R_target: FloatArray | None,
    tol_mm: float,
    tol_rad: float,
    max_iter: int,
    clip: bool = False,
) -> _Solved:
    """Damped Gauss-Newton on ``robot`` from ``q0`` towards the targets, batched over rows.

    ``R_target`` None matches positions only. Each row has its own damping ``lambda``: the step
    ``dq = J^T (J J^T + lambda I)^-1 r`` (the smallest-norm damped step, right for 3 or 6
    equations on 6 joints; ``(J^T J + lambda I)^-1 J^T r`` when there are more equations than
    joints) is taken if it lowers the residual (then ``lambda`` shrinks tenfold) and refused
    otherwise (``lambda`` grows tenfold). ``clip`` keeps iterates inside the joint limits.
    """
    pose = R_target is not None
    scale = length_scale(robot)
    n_rows, n_joints = q0.shape
    q = q0.copy()
    if clip:
        q = np.clip(q, robot.q_min, robot.q_max)
    dp, dr = _residuals(robot, q, p_target, R_target)
    e_pos = np.linalg.norm(dp, axis=1)
    e_rot = np.linalg.norm(dr, axis=1)
    converged = (e_pos <= tol_mm) & (e_rot <= tol_rad)
    stalled = np.zeros(n_rows, dtype=bool)
    iterations = np.zeros(n_rows, dtype=np.int64)
    lam = np.full(n_rows, _LAMBDA0)
    for _ in range(max_iter):
        act = np.flatnonzero(~converged & ~stalled)
        if act.size == 0:
            break
        qa = q[act]
        _, J = joint_jacobian(robot, bent(robot, qa))  # d bent / d q = 1 + c dtau/dq ~ 1
        dpa, dra = _residuals(robot, qa, p_target[act], None if R_target is None else R_target[act])
        r, Js = _scaled(dpa, dra, J, scale, pose)
        m = r.shape[1]
        if m <= n_joints:
            A = Js @ np.swapaxes(Js, 1, 2) + lam[act, None, None] * np.eye(m)
            y = np.linalg.solve(A, r[:, :, None])
            dq = (np.swapaxes(Js, 1, 2) @ y)[:, :, 0]
        else:
            JT = np.swapaxes(Js, 1, 2)
            A = JT @ Js + lam[act, None, None] * np.eye(n_joints)
            dq = np.linalg.solve(A, (JT @ r[:, :, None]))[:, :, 0]
        q_try = qa + dq
        if clip:
            q_try = np.clip(q_try, robot.q_min, robot.q_max)
        dpt, drt = _residuals(
            robot, q_try, p_target[act], None if R_target is None else R_target[act]
        )
        rt, _ = _scaled(dpt, drt, J, scale, pose)
        better = np.sum(rt**2, axis=1) < np.sum(r**2, axis=1)
        iterations[act] += 1
        win = act[better]
        q[win] = q_try[better]
        e_pos[win] = np.linalg.norm(dpt[better], axis=1)
        e_rot[win] = np.linalg.norm(drt[better], axis=1)
        lam[win] = np.maximum(lam[win] / 10.0, _LAMBDA_MIN)
        lose = act[~better]
        lam[lose] *= 10.0
        stalled[lose] = lam[lose] > _LAMBDA_MAX
        converged[win] = (e_pos[win] <= tol_mm) & (e_rot[win] <= tol_rad)
    return _Solved(q, e_pos, e_rot, converged, iterations)


# --- refusals ----------------------------------------------------------------------------------


def _refusals(
    robot: Robot,
    solved: _Solved,
    sigma: FloatArray,
    tol_mm: float,
    tol_rad: float,
    pose: bool,
    max_iter: int,
    threshold: float,
    labels: IntArray | None = None,
) -> tuple[BoolArray, tuple[str, ...]]:
    """``ok`` flags and one reason sentence per row; ``labels`` are the target numbers."""
    below = solved.q < robot.q_min - LIMIT_SLACK
    above = solved.q > robot.q_max + LIMIT_SLACK
    reasons: list[str] = []
    for i in range(solved.q.shape[0]):
        parts: list[str] = []
        if not solved.converged[i]:
            gap = f"{solved.position_error[i]:.6g} mm"
            if pose:
                gap += f" and {solved.rotation_error[i]:.3g} rad"
            parts.append(
                f"out of reach: no convergence to {tol_mm:g} mm"
                + (f" and {tol_rad:.3g} rad" if pose else "")
                + f" within {max_iter} iterations, the calibrated model stays {gap} from the target"
            )
        for j in np.flatnonzero(below[i] | above[i]):
            parts.append(
                f"joint {j + 1} ({robot.joint_names[j]}) would be at "
                f"{np.degrees(solved.q[i, j]):.4f} deg, outside its limits "
                f"[{np.degrees(robot.q_min[j]):g}, {np.degrees(robot.q_max[j]):g}] deg"
            )
        if not sigma[i] >= threshold:
            parts.append(
                f"singular configuration: the smallest scale-free singular value of the joint "
                f"Jacobian is {sigma[i]:.3g}, below {threshold:g}"
            )
        label = i if labels is None else int(labels[i])
        reasons.append(f"target {label}: " + "; ".join(parts) + "." if parts else "")
    ok = np.array([not r for r in reasons], dtype=bool)
    return ok, tuple(reasons)


# --- public entry points ------------------------------------------------------------------------


#: A calibrated model differs from its nominal robot by a calibration's worth at most: beyond
#: these (mm, rad) on any link parameter it was calibrated from another robot.
SAME_ROBOT_MM = 50.0
SAME_ROBOT_RAD = np.radians(5.0)


def _check_pair(nominal: Robot, calibrated: Robot) -> None:
    if nominal.n_joints != calibrated.n_joints:
        raise InputError(
            f"nominal robot {nominal.name!r} has {nominal.n_joints} joints, calibrated "
            f"{calibrated.name!r} has {calibrated.n_joints}"
        )


def check_same_robot(nominal: Robot, calibrated: Robot) -> None:
    """Refuse a calibrated model that was not calibrated from ``nominal``: another joint count,
    other joint limits, or a link parameter far beyond what a calibration changes
    (:data:`SAME_ROBOT_MM`, :data:`SAME_ROBOT_RAD`; the base and the tool point are not
    compared: a calibration fits them). What ``robcal compensate`` checks first."""
    _check_pair(nominal, calibrated)
    for j in range(nominal.n_joints):
        for side, a, b in (("min", nominal.q_min, calibrated.q_min),
                           ("max", nominal.q_max, calibrated.q_max)):  # fmt: skip
            if abs(a[j] - b[j]) > 1e-6:
                raise InputError(
                    f"calibrated {calibrated.name!r} has joint {j + 1} limit {side} "
                    f"{np.degrees(b[j]):.6g} deg, nominal {nominal.name!r} {np.degrees(a[j]):.6g}"
                    " deg: the model was not calibrated from this robot (--nominal)"
                )
    worst: tuple[float, str, float, float, str] | None = None
    for p_nom, p_cal in zip(nominal.parameters(), calibrated.parameters(), strict=True):
        if p_nom.block not in ("alpha", "a", "theta", "d", "beta"):
            continue
        limit = SAME_ROBOT_RAD if p_nom.kind == "angle" else SAME_ROBOT_MM
        excess = abs(p_cal.nominal - p_nom.nominal) / limit
        if excess > 1.0 and (worst is None or excess > worst[0]):
            worst = (excess, p_nom.name, p_cal.nominal, p_nom.nominal, p_nom.kind)
    if worst is not None:
        _, name, mine, theirs, kind = worst
        unit, f = ("deg", np.degrees(1.0)) if kind == "angle" else ("mm", 1.0)
        raise InputError(
            f"calibrated {calibrated.name!r} has {name} = {mine * f:.6g} {unit} but nominal "
            f"{nominal.name!r} has {theirs * f:.6g} {unit}, more than any calibration changes: "
            "the model was not calibrated from this robot (name the right one with --nominal)"
        )


def _check_options(match: str, tol_mm: float, max_iter: int, threshold: float) -> None:
    if match not in ("pose", "position"):
        raise InputError(f"match must be 'pose' or 'position', got {match!r}")
    if not tol_mm > 0:
        raise InputError(f"tol_mm must be > 0, got {tol_mm!r}")
    if max_iter < 0:
        raise InputError(f"max_iter must be >= 0, got {max_iter!r}")
    if not threshold >= 0:
        raise InputError(f"singular_threshold must be >= 0, got {threshold!r}")


def compensate_joints(
    nominal: Robot,
    calibrated: Robot,
    q_program: ArrayLike,
    *,
    match: Match = "pose",
    tol_mm: float = 1e-6,
    tol_rad: float | None = None,
    max_iter: int = 50,
    singular_threshold: float = SINGULAR_THRESHOLD,
    labels: ArrayLike | None = None,
) -> Compensation:
    """Correct joint programs so the calibrated robot reaches what the nominal model promises.

    Parameters
    ----------
    nominal : Robot
        The controller's model; it defines the targets.
    calibrated : Robot
        The identified model of the real robot; the corrected commands are solved on it.
    q_program : array of shape (n_targets, n_joints)
        Joint programs (rad). Row ``k``'s target is the nominal tool point and world-from-flange
        orientation at ``q_program[k]``; the solve starts from ``q_program[k]``.
    match : {"pose", "position"}
        ``"pose"``: tool point and flange orientation (6 equations). ``"position"``: tool point
        only (3 equations; the damped steps take the smallest joint change).
    tol_mm : float
        Convergence tolerance on the tool point (mm).
    tol_rad : float, optional
        Convergence tolerance on the orientation (rad), pose mode only. Default ``tol_mm / L``
        with ``L`` the calibrated robot's :func:`length_scale`.
    max_iter : int
        Iteration limit.
    singular_threshold : float
        Smallest accepted scale-free singular value of the joint Jacobian at the solution
        (6 x n_joints for ``"pose"``, 3 x n_joints for ``"position"``).
    labels : array of int, shape (n_targets,), optional
        The number each target's refusal sentence gives it (``"target <label>: ..."``), e.g.
        its row in the targets file; default 0-based indices.

    Returns
    -------
    Compensation
        ``q`` (n_targets, n_joints) rad; ``predicted_error`` (n_targets,) mm against the nominal
        tool points; ``ok``, ``reasons``, ``iterations``. Refused rows keep the last iterate.

    Raises
    ------
    InputError
        If the robots differ in joint count, ``q_program`` has the wrong shape or holds a value
        that is not finite, or an option is invalid.
    """
    _check_pair(nominal, calibrated)
    _check_options(match, tol_mm, max_iter, singular_threshold)
    q0 = nominal.check_configurations(q_program, "q_program")
    R_target, p_target = _flange_and_point(nominal, q0)
    return _correct(
        calibrated, q0, p_target, R_target, match, tol_mm, tol_rad, max_iter, singular_threshold,
        _labels(labels, q0.shape[0]),
    )  # fmt: skip


def _labels(labels: ArrayLike | None, n: int) -> IntArray:
    """Target numbers for the refusal sentences: ``labels`` or ``0..n-1``."""
    if labels is None:
        return np.arange(n, dtype=np.int64)
    out = np.asarray(labels, dtype=np.int64).reshape(-1)
    if out.size != n:
        raise InputError(f"labels has {out.size} entries for {n} targets")
    return out


def _correct(
    calibrated: Robot,
    q0: FloatArray,
    p_target: FloatArray,
    R_target: FloatArray,
    match: Match,
    tol_mm: float,
    tol_rad: float | None,
    max_iter: int,
    threshold: float,
    labels: IntArray | None = None,
) -> Compensation:
    """Solve on ``calibrated`` from ``q0`` for the targets and judge every row."""
    pose = match == "pose"
    t_rad = tol_mm / length_scale(calibrated) if tol_rad is None else tol_rad
    solved = _solve(calibrated, q0, p_target, R_target if pose else None, tol_mm, t_rad, max_iter)
    sigma = _min_singular_value(calibrated, solved.q, pose)
    ok, reasons = _refusals(
        calibrated, solved, sigma, tol_mm, t_rad, pose, max_iter, threshold, labels
    )
    _, rot = _residuals(calibrated, solved.q, p_target, R_target)
    return Compensation(
        q=solved.q,
        predicted_error=solved.position_error,
        ok=ok,
        reasons=reasons,
        iterations=solved.iterations,
        predicted_rotation_error=np.linalg.norm(rot, axis=1),
        min_singular_value=sigma,
        match=match,
    )


def _starts(robot: Robot) -> FloatArray:
    """Fixed IK starts (5, n_joints): the middle of the ranges, then four offsets of it.

    The offsets are a quarter of each range (half-way from the middle to a limit) with signs all
    +, all -, alternating +- and alternating -+. The middle alone would not do: the ER20-C10's
    middle has ``q5 = 0``, the wrist singularity.
    """
    mid = 0.5 * (robot.q_min + robot.q_max)
    quarter = 0.25 * (robot.q_max - robot.q_min)
    alt = np.where(np.arange(robot.n_joints) % 2 == 0, 1.0, -1.0)
    signs = np.stack([np.zeros_like(alt), np.ones_like(alt), -np.ones_like(alt), alt, -alt])
    return np.asarray(mid + signs * quarter, dtype=np.float64)


def compensate_positions(
    nominal: Robot,
    calibrated: Robot,
    targets_mm: ArrayLike,
    q_start: ArrayLike | None = None,
    *,
    tol_mm: float = 1e-6,
    tol_rad: float | None = None,
    max_iter: int = 50,
    singular_threshold: float = SINGULAR_THRESHOLD,
    labels: ArrayLike | None = None,
) -> Compensation:
    """Joint commands at which the calibrated robot puts its tool point on desired positions.

    Two stages, both batched over targets:

    1. A nominal solution: damped Gauss-Newton on the *nominal* model for the tool point only,
       iterates kept inside the joint limits. It starts from ``q_start`` when given (the user's
       program for these positions; refined if it is not already a nominal solution). Without
       ``q_start`` it starts from the middle of the joint ranges and from four fixed offsets of
       it (a quarter of each range, signs all +, all -, alternating) and keeps, per target, the
       converged solution whose 6 x n_joints joint Jacobian is best conditioned (largest
       scale-free smallest singular value); if no start converged, the closest.
    2. The correction: on the *calibrated* model, the tool point on the target *and* the flange
       orientation of the nominal solution (the pose mode of :func:`compensate_joints`). A tool
       position alone leaves a 6R arm three degrees of freedom; holding the orientation the
       nominal program would have had makes the task well posed and keeps the tool pointing the
       way the program expects.

    Parameters
    ----------
    nominal : Robot
        The controller's model.
    calibrated : Robot
        The identified model of the real robot.
    targets_mm : array of shape (n_targets, 3)
        Desired tool points in the world frame (mm).
    q_start : array of shape (n_targets, n_joints), optional
        Nominal joint solutions to start from (rad).
    tol_mm : float
        Tolerance on the tool point, in both stages (mm).
    tol_rad : float, optional
        Tolerance on the orientation in stage 2 (rad); default ``tol_mm / L``.
    max_iter : int
        Iteration limit of each stage (and of each start in stage 1).
    singular_threshold : float
        Smallest accepted scale-free singular value of the 6 x n_joints joint Jacobian of the
        calibrated model at the solution.
    labels : array of int, shape (n_targets,), optional
        The number each target's refusal sentence gives it (default 0-based indices).

    Returns
    -------
    Compensation
        ``predicted_error`` is the calibrated tool point's distance to ``targets_mm`` (mm);
        ``predicted_rotation_error`` the orientation residual against the nominal solution's
        flange (rad); ``iterations`` counts both stages (all starts of stage 1). A target the
        nominal model cannot reach within the joint limits is refused as out of reach, with the
        nominal model's remaining distance.

    Raises
    ------
    InputError
        On wrong shapes, values that are not finite, or invalid options.
    """
    _check_pair(nominal, calibrated)
    _check_options("pose", tol_mm, max_iter, singular_threshold)
    targets = _check_targets(targets_mm)
    check_target_scale(nominal, targets)
    stage1 = _nominal_solutions(nominal, targets, q_start, tol_mm, max_iter)
    return _correct_nominal_solutions(
        nominal, calibrated, targets, stage1, tol_mm, tol_rad, max_iter, singular_threshold,
        _labels(labels, targets.shape[0]),
    )  # fmt: skip


def _check_targets(targets_mm: ArrayLike) -> FloatArray:
    """Desired tool points as an (n_targets, 3) array (mm; one point may be given as (3,)).

    Raises :class:`InputError` on another shape or on a value that is not finite.
    """
    targets = np.asarray(targets_mm, dtype=np.float64)
    if targets.ndim == 1:
        targets = targets[None, :]
    if targets.ndim != 2 or targets.shape[1] != 3:
        raise InputError(f"targets_mm has shape {targets.shape}; expected (n_targets, 3)")
    if not np.all(np.isfinite(targets)):
        row = int(np.argwhere(~np.isfinite(targets))[0, 0])
        raise InputError(f"targets_mm row {row} holds a value that is not finite")
    return targets


#: Targets all within this share of the reach (:func:`length_scale`) of the base origin are
#: metres read as mm.
METRES_SHARE = 0.02


def check_target_scale(robot: Robot, targets: FloatArray) -> None:
    """Raise :class:`DataError` when every target (mm) lies within :data:`METRES_SHARE` of the
    robot's reach of its base origin: inside the base, where no tool point goes, and where
    positions written in metres land when read as mm."""
    reach = length_scale(robot)
    largest = float(np.max(np.linalg.norm(targets, axis=1), initial=0.0))
    if reach > 100.0 and 0.0 < largest < METRES_SHARE * reach:
        raise DataError(
            f"every target lies within {largest:.4g} mm of the base origin, while {robot.name} "
            f"reaches about {reach:.4g} mm: the positions look like metres; add --length-unit m"
        )


@dataclass(frozen=True)
class _NominalSolution:
    """Stage 1 of :func:`compensate_positions`: the nominal solution chosen for each target."""

    q: FloatArray  # (n, n_joints) rad
    reached: BoolArray  # (n,) the nominal model reaches the target there
    position_error: FloatArray  # (n,) mm, the nominal model's remaining distance
    iterations: IntArray  # (n,) over every start of the target


def _start_configurations(
    nominal: Robot, q_start: ArrayLike | None, n: int
) -> tuple[FloatArray, int]:
    """Stage 1's starts, shape (n * k, n_joints), and ``k``, the number of starts per target.

    ``q_start`` itself (``k = 1``) when given, else the fixed :func:`_starts` for every target
    (row ``i * k + j``: target ``i`` from start ``j``).
    """
    if q_start is not None:
        starts = nominal.check_configurations(q_start, "q_start")
        if starts.shape[0] != n:
            raise InputError(f"q_start has {starts.shape[0]} rows for {n} targets")
        return starts, 1
    s = _starts(nominal)
    return np.tile(s, (n, 1)), s.shape[0]


def _nominal_solutions(
    nominal: Robot, targets: FloatArray, q_start: ArrayLike | None, tol_mm: float, max_iter: int
) -> _NominalSolution:
    """Stage 1: the tool point on each target with the *nominal* model, within the limits.

    Damped Gauss-Newton for the position only, iterates clipped to the joint limits, from every
    start of :func:`_start_configurations`; per target the converged solution with the best
    conditioned 6 x n_joints joint Jacobian (largest scale-free smallest singular value) is
    kept, or the closest if no start converged.
    """
    n = targets.shape[0]
    starts, k = _start_configurations(nominal, q_start, n)
    stacked = np.repeat(targets, k, axis=0)
    nom = _solve(nominal, starts, stacked, None, tol_mm, np.inf, max_iter, clip=True)
    sigma = _min_singular_value(nominal, nom.q, pose=True)
    score = np.where(nom.converged, sigma, -nom.position_error)
    best = np.argmax(score.reshape(n, k), axis=1) + k * np.arange(n)
    return _NominalSolution(
        q=nom.q[best],
        reached=nom.converged[best],
        position_error=nom.position_error[best],
        iterations=nom.iterations.reshape(n, k).sum(axis=1),
    )


def _correct_nominal_solutions(
    nominal: Robot,
    calibrated: Robot,
    targets: FloatArray,
    stage1: _NominalSolution,
    tol_mm: float,
    tol_rad: float | None,
    max_iter: int,
    threshold: float,
    labels: IntArray,
) -> Compensation:
    """Stage 2: on the *calibrated* model, the target point and the nominal solution's flange.

    Only where stage 1 found a nominal solution; the other targets keep the nominal model's
    closest configuration and are refused as out of reach.
    """
    n = targets.shape[0]
    R_nom, _ = _flange_and_point(nominal, stage1.q)
    q = stage1.q.copy()
    iterations = stage1.iterations.copy()
    sigma_cal = _min_singular_value(calibrated, stage1.q, pose=True)
    _, p_cal = _flange_and_point(calibrated, stage1.q)
    error = np.linalg.norm(p_cal - targets, axis=1)
    rot = np.zeros(n)
    ok = np.zeros(n, dtype=bool)
    reasons = [
        f"target {labels[i]}: out of reach: no configuration within the joint limits brings the "
        f"nominal model closer than {stage1.position_error[i]:.6g} mm to the target (the "
        f"calibrated model is {error[i]:.6g} mm from it at that configuration)."
        for i in range(n)
    ]
    rows = np.flatnonzero(stage1.reached)
    if rows.size:
        comp = _correct(
            calibrated, stage1.q[rows], targets[rows], R_nom[rows], "pose",
            tol_mm, tol_rad, max_iter, threshold, labels=labels[rows],
        )  # fmt: skip
        q[rows] = comp.q
        iterations[rows] += comp.iterations
        error[rows] = comp.predicted_error
        rot[rows] = comp.predicted_rotation_error
        sigma_cal[rows] = comp.min_singular_value
        ok[rows] = comp.ok
        for i, reason in zip(rows, comp.reasons, strict=True):
            reasons[i] = reason
    return Compensation(
        q=q,
        predicted_error=error,
        ok=ok,
        reasons=tuple(reasons),
        iterations=iterations,
        predicted_rotation_error=rot,
        min_singular_value=sigma_cal,
        match="pose",
    )
