"""Joint blocks against formulas written here, not against themselves.

The reference is a plain modified-DH forward kinematics (the frame recursion of
:mod:`robcal.gravity`'s notes, coded again below, checked against :func:`robcal.kinematics.forward`)
and gravity torques as central differences of the potential energy ``V = -sum m g . r``
(``tau = -dV/dq``), so that a compliant joint bent the wrong way, a torque of the wrong sign or a
deflection applied to the wrong joint shows here whatever robcal's own code says. Compensation is
checked against the *true* compliant robot: the commanded joints, bent until the spring balances
gravity (the fixed point ``q_eff = q + c tau(q_eff)``, not robcal's first-order formula), must reach
the nominal targets.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

import joint_scale_block  # noqa: F401  (registers the test-only transmission block)
from robcal.compensation import compensate_joints
from robcal.gravity import Payload, lumped_masses
from robcal.io import load_robot
from robcal.kinematics import forward, tool_points
from robcal.problems.chain import JOINT_BLOCKS, Chain, joint_block
from robcal.problems.compliance import PAYLOAD_COM_MM, PAYLOAD_KG, Compliance, bent
from robcal.robot import Robot
from robcal.rotations import rpy_matrix
from robcal.simulation import SEED_ERRORS, SEED_JOINT_RANGES_DEG

LINK_KG = (60.0, 80.0, 45.0, 25.0, 8.0, 2.0)
PAYLOAD = Payload(20.0, [10.0, -5.0, 100.0])
#: Compliance on joints 2, 3 and 5 (rad/(N m)): deflections of a few mrad.
C = np.array([0.0, 3e-6, 2e-6, 0.0, 4e-6, 0.0])


def _frames(robot: Robot, q: np.ndarray) -> list[np.ndarray]:
    """World-from-frame-i transforms (n_poses, 4, 4) for i = 1..n: the MDH recursion
    ``Rx(alpha[i-1]) Tx(a[i-1]) Ry(beta[i-1]) Rz(theta[i] + q[i]) Tz(d[i])``, base first."""
    n_poses = q.shape[0]
    T = np.tile(np.eye(4), (n_poses, 1, 1))
    T[:, :3, :3] = rpy_matrix(*robot.base[3:])
    T[:, :3, 3] = robot.base[:3]
    out = []
    for j in range(robot.n_joints):
        ca, sa = np.cos(robot.alpha[j]), np.sin(robot.alpha[j])
        cb, sb = np.cos(robot.beta[j]), np.sin(robot.beta[j])
        fixed = np.array([[1, 0, 0, robot.a[j]], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1.0]])
        fixed = fixed @ np.array([[cb, 0, sb, 0], [0, 1, 0, 0], [-sb, 0, cb, 0], [0, 0, 0, 1.0]])
        ang = robot.theta[j] + q[:, j]
        turn = np.zeros((n_poses, 4, 4))
        turn[:, 0, 0], turn[:, 0, 1] = np.cos(ang), -np.sin(ang)
        turn[:, 1, 0], turn[:, 1, 1] = np.sin(ang), np.cos(ang)
        turn[:, 2, 2] = turn[:, 3, 3] = 1.0
        turn[:, 2, 3] = robot.d[j]
        T = T @ fixed @ turn
        out.append(T)
    return out


def _tool(robot: Robot, q: np.ndarray) -> np.ndarray:
    flange = _frames(robot, q)[-1]
    return np.asarray(flange[:, :3, :3] @ robot.tool + flange[:, :3, 3])


def _potential(robot: Robot, q: np.ndarray, payload_kg: Any = None, com: Any = None) -> np.ndarray:
    """``V = -sum_k m_k g . r_k`` (J) of the links and the payload at ``q`` (r in metres)."""
    frames = _frames(robot, q)
    g = np.asarray(robot.gravity)
    V = np.zeros(q.shape[0])
    for link, T in zip(robot.masses, frames, strict=True):
        r = T[:, :3, :3] @ link.com + T[:, :3, 3]
        V -= link.mass * (r @ g) * 1e-3
    pay = robot.payload
    mass = (pay.mass if pay else 0.0) if payload_kg is None else np.asarray(payload_kg)
    c = (pay.com if pay else np.zeros(3)) if com is None else np.asarray(com)
    flange = frames[-1]
    r = np.einsum("pij,pj->pi", flange[:, :3, :3], np.broadcast_to(c, (q.shape[0], 3)))
    V -= mass * ((r + flange[:, :3, 3]) @ g) * 1e-3
    return V


def _torques(robot: Robot, q: np.ndarray, payload_kg: Any = None, com: Any = None) -> np.ndarray:
    """``tau_j = -dV/dq_j`` by central differences (N m)."""
    h = 1e-6
    tau = np.empty_like(q)
    for j in range(q.shape[1]):
        e = np.zeros(q.shape[1])
        e[j] = h
        up = _potential(robot, q + e, payload_kg, com)
        down = _potential(robot, q - e, payload_kg, com)
        tau[:, j] = -(up - down) / (2 * h)
    return tau


def _compliant() -> tuple[Robot, Robot, np.ndarray]:
    er20 = load_robot("er20_c10")
    nominal = replace(er20, masses=lumped_masses(er20, LINK_KG), payload=PAYLOAD)
    true = replace(nominal.with_errors(SEED_ERRORS), compliance=C)
    box = np.radians(np.array(SEED_JOINT_RANGES_DEG, dtype=np.float64))
    q = np.random.default_rng(5).uniform(box[:, 0] * 0.8, box[:, 1] * 0.8, (20, 6))
    return nominal, true, q


def _spring(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The true compliant robot's joints at command ``q``: ``q_eff = q + c tau(q_eff)``, iterated
    to the fixed point with this file's torques."""
    q_eff = q.copy()
    for _ in range(30):
        q_eff, before = q + robot.compliance * _torques(robot, q_eff), q_eff
        if np.abs(q_eff - before).max() < 1e-14:
            break
    return q_eff


def test_the_reference_kinematics_is_robcals() -> None:
    """The reference above is the model robcal computes (so the checks below test the blocks,
    not a different convention)."""
    _, true, q = _compliant()
    flange = forward(true, q)
    np.testing.assert_allclose(_frames(true, q)[-1], flange, atol=1e-9)
    np.testing.assert_allclose(_tool(true, q), tool_points(true, q), atol=1e-9)


def test_compliance_deflection_is_c_times_minus_the_potentials_derivative() -> None:
    nominal, _, q = _compliant()
    tau = _torques(nominal, q)
    assert np.abs(tau[:, 1]).max() > 500.0  # hundreds of N m on the shoulder
    dq, d = Compliance(C, nominal).deflection(nominal, q, {})
    np.testing.assert_allclose(dq, C * tau, atol=1e-9 * np.abs(C * tau).max())
    for j in range(6):
        np.testing.assert_allclose(d[:, j, j], tau[:, j], rtol=1e-6, atol=1e-6)
    assert np.count_nonzero(d - d * np.eye(6)) == 0  # diagonal: joint j bends by its own c_j
    many = Compliance.zero(nominal).deflection_many(nominal, q, np.stack([C, 2 * C]), {})
    np.testing.assert_allclose(many, [C * tau, 2 * C * tau], atol=1e-9)


def test_per_pose_payloads_bend_as_their_own_weight_says() -> None:
    nominal, _, q = _compliant()
    kg = np.linspace(0.0, 35.0, q.shape[0])
    com = np.random.default_rng(1).normal(0.0, 80.0, (q.shape[0], 3))
    tau = _torques(nominal, q, kg, com)
    data = {PAYLOAD_KG: kg, PAYLOAD_COM_MM: com}
    dq, _ = Compliance(C, nominal).deflection(nominal, q, data)
    np.testing.assert_allclose(dq, C * tau, atol=1e-9 * np.abs(C * tau).max())


def test_bent_is_the_commanded_angle_plus_c_times_the_gravity_torque() -> None:
    _, true, q = _compliant()
    expected = q + C * _torques(true, q)
    np.testing.assert_allclose(bent(true, q), expected, atol=1e-12)
    assert np.abs(expected - q).max() > 1e-3  # rad: the check is not about round-off


def test_gravity_bends_the_robot_downhill() -> None:
    """A spring yields to the load: the bent configuration has less potential energy than the
    commanded one, at every pose (a sign error raises it)."""
    _, true, q = _compliant()
    drop = _potential(true, q) - _potential(true, bent(true, q))
    assert np.all(drop > 0)
    # first order: the energy released is tau . dq = sum c tau^2
    tau = _torques(true, q)
    np.testing.assert_allclose(drop, np.sum(C * tau**2, axis=1), rtol=0.05)


def test_compensation_makes_the_true_compliant_robot_reach_the_nominal_targets() -> None:
    nominal, true, q = _compliant()
    comp = compensate_joints(nominal, true, q, match="position")
    ok = comp.ok
    assert ok.sum() >= 16
    wanted = _tool(nominal, q[ok])
    cmd = comp.q[ok]
    # the robot bent to first order, with this file's torques: reached to the solver's tolerance
    first = np.linalg.norm(_tool(true, cmd + C * _torques(true, cmd)) - wanted, axis=1)
    assert first.max() < 1e-4
    # ignoring the compliance misses by the deflection
    rigid = compensate_joints(nominal, replace(true, compliance=np.zeros(6)), q[ok],
                              match="position")  # fmt: skip
    missed = np.linalg.norm(_tool(true, _spring(true, rigid.q)) - wanted, axis=1)
    assert np.median(missed) > 1.0
    # the true spring (the fixed point) differs from first order by c dtau/dq of the deflection,
    # well under 5% of it (c_j |dtau_j/dq_j| is below 0.01 here)
    err = np.linalg.norm(_tool(true, _spring(true, cmd)) - wanted, axis=1)
    assert np.all(err < 0.05 * missed)


#: Each registered joint block's deflection, by a formula written here: ``(block with values v,
#: robot, q, pose data) -> dq``. A new block registers a formula here too.
INDEPENDENT = {
    "compliance": lambda v, robot, q, data: v * _torques(robot, q, data.get(PAYLOAD_KG)),
    "joint-scale": lambda v, robot, q, data: v * q * data.get("gain", np.ones(len(q)))[:, None],
    # the joints tau rows earlier, to second order: q(t - tau) = q - tau q' + tau**2 q'' / 2
    "latency": lambda v, robot, q, data: (
        -v[0] * data["joint_velocity"] + v[0] ** 2 / 2 * data["joint_acceleration"]
    ),
    "harmonics": lambda v, robot, q, data: _harmonics(v, q),
    # half the play against the last motion: -b/2 after moving up, +b/2 after moving down
    "backlash": lambda v, robot, q, data: -v / 2 * data["joint_direction"],
}


def _harmonics(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    """sum_k s_jk sin(k q_j) + c_jk cos(k q_j), two harmonics, values per joint s1 c1 s2 c2."""
    out = np.zeros_like(q)
    for j in range(q.shape[1]):
        s1, c1, s2, c2 = v[4 * j : 4 * j + 4]
        out[:, j] = s1 * np.sin(q[:, j]) + c1 * np.cos(q[:, j])
        out[:, j] += s2 * np.sin(2 * q[:, j]) + c2 * np.cos(2 * q[:, j])
    return out


def _last_motion(q: np.ndarray) -> np.ndarray:
    """The sign of each joint's last row-to-row change; the first row the first change's."""
    s = np.sign(np.diff(q, axis=0, prepend=q[:1] - (q[1:2] - q[:1])))
    return s


#: Values of each block in the test below, and its pose data.
VALUES = {
    "compliance": C,
    "joint-scale": np.array([1e-3, -2e-3, 3e-3, 0.0, 1e-3, -1e-3]),
    "latency": np.array([0.3]),
    "harmonics": np.linspace(-2e-3, 3e-3, 24),
    "backlash": np.radians([0.05, 0.1, 0.08, 0.0, 0.1, 0.02]),
}


def _pose_data(name: str, q: np.ndarray, rng: np.random.Generator) -> dict[str, Any]:
    if name == "compliance":
        return {PAYLOAD_KG: rng.uniform(0.0, 30.0, len(q))}
    if name == "latency":  # derivatives by plain differences (any per-pose values would do)
        v = np.gradient(q, axis=0)
        return {"joint_velocity": v, "joint_acceleration": np.gradient(v, axis=0)}
    if name == "backlash":
        return {"joint_direction": _last_motion(q)}
    return {"gain": rng.uniform(0.5, 1.5, len(q))}


#: Each registered length block, by a formula written here: ``(values, robot, pose data) ->
#: the robot each pose's reading sees`` (a list), its lengths scaled there.
INDEPENDENT_LENGTHS = {
    # every a, d and the tool point (1 + alpha (T - 20 deg C)) times longer; the base is no link
    "thermal": lambda v, robot, data: [
        replace(robot, a=robot.a * f, d=robot.d * f, tool=robot.tool * f)
        for f in 1.0 + v[0] * (data["temperature_c"] - 20.0)
    ],
}


def test_every_registered_block_has_an_independent_formula() -> None:
    assert set(JOINT_BLOCKS) == set(INDEPENDENT) | set(INDEPENDENT_LENGTHS)


def test_a_chain_with_thermal_expansion_is_each_pose_at_its_own_lengths() -> None:
    """Each pose's tool point as this file's MDH frames give it with the lengths scaled at that
    pose's temperature (a robot per pose), on a robot placed away from the origin."""
    nominal, _, q = _compliant()
    robot = replace(nominal, base=np.array([400.0, -250.0, 120.0, 0.01, -0.02, 0.4]),
                    tool=np.array([20.0, -15.0, 210.0]))  # fmt: skip
    data = {"temperature_c": np.linspace(15.0, 45.0, len(q))}
    v = np.array([2.3e-5])  # aluminium
    chain = Chain(robot, (joint_block("thermal", robot).with_vector(v),), data)
    x = np.concatenate([robot.to_vector(), v])
    robots = INDEPENDENT_LENGTHS["thermal"](v, robot, data)
    expected = np.concatenate([_tool(r, q[i : i + 1]) for i, r in enumerate(robots)])
    np.testing.assert_allclose(chain.points(x, q), expected, atol=1e-9)
    moved = np.linalg.norm(expected - _tool(robot, q), axis=1)
    assert moved.max() > 0.5 and moved[np.argmin(np.abs(data["temperature_c"] - 20))] < 0.05
    many = chain.many(np.stack([x, x])).tool_points(q, np.arange(len(q)))
    np.testing.assert_allclose(many[1], expected, atol=1e-9)
    p, _ = chain.points_and_jacobian(x, q)
    np.testing.assert_allclose(p, expected, atol=1e-9)
    assert np.abs(chain.points(x, q, {}) - _tool(robot, q)).max() < 1e-9  # no data: 20 deg C


@pytest.mark.parametrize("name", sorted(INDEPENDENT))  # the joint blocks
def test_a_chain_with_each_block_is_the_robot_at_the_deflected_joints(name: str) -> None:
    nominal, _, q = _compliant()
    rng = np.random.default_rng(8)
    values = VALUES
    data = _pose_data(name, q, rng)
    block = joint_block(name, nominal).with_vector(values[name])
    chain = Chain(nominal, (block,), data)
    x = np.concatenate([nominal.to_vector(), values[name]])
    expected = _tool(nominal, q + INDEPENDENT[name](values[name], nominal, q, data))
    np.testing.assert_allclose(chain.points(x, q), expected, atol=1e-7)
    moved = np.linalg.norm(expected - _tool(nominal, q), axis=1)
    assert moved.max() > 1.0  # mm: the blocks visibly move the tool
    # the many-sets path agrees with the single one
    many = chain.many(np.stack([x, x])).tool_points(q, np.arange(len(q)))
    np.testing.assert_allclose(many[1], expected, atol=1e-7)


def test_a_one_sample_latency_puts_the_tool_where_the_previous_row_had_it() -> None:
    """On a smooth path, the chain with ``latency = 1`` (velocities from robcal's own row
    derivatives) gives each row the tool point this file's MDH frames give at the row before."""
    from robcal.problems.latency import row_data

    nominal = load_robot("er20_c10").with_errors(SEED_ERRORS)
    i = np.arange(300, dtype=float)[:, None]
    q = 0.5 * np.sin(0.02 * np.linspace(0.5, 1.5, 6) * i + np.arange(6))
    chain = Chain(nominal, (joint_block("latency", nominal).with_vector([1.0]),), row_data(q))
    x = np.concatenate([nominal.to_vector(), [1.0]])
    late = chain.points(x, q)[3:-3]
    before = _tool(nominal, q)[2:-4]
    assert np.abs(late - before).max() < 1e-3  # mm, against steps of about 10 mm
    assert np.linalg.norm(np.diff(_tool(nominal, q), axis=0), axis=1).mean() > 5.0


def _wall_mounted() -> tuple[Robot, np.ndarray]:
    """The compliant ER20 on a wall (gravity along world -x), link masses and no payload."""
    er20 = load_robot("er20_c10")
    robot = replace(er20, masses=lumped_masses(er20, LINK_KG), payload=None,
                    gravity=(-9.80665, 0.0, 0.0), compliance=C)  # fmt: skip
    _, _, q = _compliant()
    return robot, q


def test_bent_and_the_block_use_the_robots_own_gravity_masses_and_no_payload() -> None:
    robot, q = _wall_mounted()
    tau = _torques(robot, q)
    assert np.abs(tau[:, 0]).max() > 100.0  # on a wall joint 1 carries the arm's weight
    np.testing.assert_allclose(bent(robot, q), q + C * tau, atol=1e-12)
    dq, _ = Compliance(C, robot).deflection(robot, q, {})
    np.testing.assert_allclose(dq, C * tau, atol=1e-12)


def test_a_block_keeps_its_masses_and_payload_through_new_values() -> None:
    nominal, _, q = _compliant()
    er20 = load_robot("er20_c10")  # no masses, no payload of its own
    block = Compliance(np.zeros(6), er20, masses=nominal.masses, payload=PAYLOAD)
    moved = block.with_vector(C)
    assert moved.masses == nominal.masses and moved.payload == PAYLOAD
    dq, _ = moved.deflection(er20, q, {})
    np.testing.assert_allclose(dq, C * _torques(nominal, q), atol=1e-12)
    records = moved.parameters(er20)
    assert [r.name for r in records] == [f"c[{j}]" for j in range(1, 7)]
    assert [r.nominal for r in records] == C.tolist()
    assert {(r.kind, r.block) for r in records} == {("compliance", "compliance")}
    assert [r.joint for r in records] == list(range(1, 7))


def test_bad_compliances_and_payloads_are_refused_in_words() -> None:
    from robcal.errors import InputError

    nominal, _, q = _compliant()
    with pytest.raises(InputError) as err:
        Compliance([0, 0, np.nan, 0, 0, 0], nominal)
    assert str(err.value) == "compliance holds a value that is not finite"
    block = Compliance(C, nominal)
    n = len(q)
    with pytest.raises(InputError) as err:
        block.deflection(nominal, q, {PAYLOAD_KG: np.r_[np.zeros(n - 1), np.inf]})
    assert str(err.value) == "pose data 'payload_kg' holds a value that is not finite"
    # the first negative pose is named, after poses of 0 kg and under 1 kg
    kg = np.r_[0.0, 0.5, 3.0, -2.0, np.zeros(n - 4)]
    with pytest.raises(InputError) as err:
        block.deflection(nominal, q, {PAYLOAD_KG: kg})
    assert str(err.value) == "pose data 'payload_kg' of pose 3 is -2 kg; expected 0 or more"
