"""Gravity torques: frames against forward kinematics, torques against the potential energy's
derivative (central differences) and against pinocchio's generalized gravity, and the UR link
masses' centres of mass against a plain standard-DH model."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from helpers import perturbed, random_q
from robcal.errors import InputError
from robcal.gravity import (
    GRAVITY,
    LinkMass,
    Payload,
    frames,
    gravity_torques,
    lumped_masses,
)
from robcal.io import load_robot
from robcal.io.urdf import write_urdf
from robcal.kinematics import forward
from robcal.robot import Robot

#: A tilted gravity, so that no term can hide behind g being along a base axis.
TILTED = (1.3, -2.1, -9.4)


def _loaded_robot(rng: np.random.Generator) -> Robot:
    """The UR5 with a perturbed geometry (base turned, Hayati beta) and its published masses."""
    ur5 = load_robot("ur5")
    return replace(perturbed(ur5, rng, beta=True), masses=ur5.masses)


def _potential(robot: Robot, q: np.ndarray, m_pay: np.ndarray, c_pay: np.ndarray,
               g: np.ndarray) -> np.ndarray:  # fmt: skip
    """V = -sum m g . r (J) from forward kinematics of every frame, r in metres."""
    R, o = frames(robot, q)
    V = -m_pay * np.einsum("pi,i->p", o[:, -1] + np.einsum("pij,pj->pi", R[:, -1], c_pay), g)
    for j, link in enumerate(robot.masses):
        V -= link.mass * ((o[:, j] + R[:, j] @ link.com) @ g)
    return V * 1e-3


def test_frames_end_at_the_flange(rng: np.random.Generator) -> None:
    robot = perturbed(load_robot("er20_c10"), rng, beta=True)
    q = random_q(robot, rng, 30)
    R, o = frames(robot, q)
    T = forward(robot, q)
    np.testing.assert_allclose(R[:, -1], T[:, :3, :3], atol=1e-13)
    np.testing.assert_allclose(o[:, -1], T[:, :3, 3], atol=1e-9)
    assert R.shape == (30, 6, 3, 3) and o.shape == (30, 6, 3)


def test_torques_are_minus_the_potentials_derivative(rng: np.random.Generator) -> None:
    robot = _loaded_robot(rng)
    n = 25
    q = random_q(robot, rng, n)
    m_pay = rng.uniform(0.0, 5.0, n)
    c_pay = rng.normal(0.0, 60.0, (n, 3))
    g = np.array(TILTED)
    tau = gravity_torques(robot, q, robot.masses, m_pay, c_pay, g)
    h = 1e-6
    fd = np.empty_like(tau)
    for j in range(robot.n_joints):
        e = np.zeros(robot.n_joints)
        e[j] = h
        up = _potential(robot, q + e, m_pay, c_pay, g)
        down = _potential(robot, q - e, m_pay, c_pay, g)
        fd[:, j] = -(up - down) / (2 * h)
    np.testing.assert_allclose(tau, fd, rtol=1e-6, atol=1e-7)
    assert np.abs(tau).max() > 1.0  # the check is not trivially on zeros


def test_torques_match_pinocchio_generalized_gravity(
    tmp_path: Path, rng: np.random.Generator
) -> None:
    pin = pytest.importorskip("pinocchio")
    robot = _loaded_robot(rng)
    payload = Payload(3.5, [12.0, -30.0, 85.0])
    model = pin.buildModelFromUrdf(str(write_urdf(robot, tmp_path / "ur5.urdf")))
    for j, link in enumerate(robot.masses):
        jid = model.getJointId(robot.joint_names[j])
        inertia = pin.Inertia(link.mass, link.com * 1e-3, np.diag([0.01, 0.02, 0.03]))
        if j == robot.n_joints - 1:
            inertia = inertia + pin.Inertia(payload.mass, payload.com * 1e-3, np.zeros((3, 3)))
        model.inertias[jid] = inertia
    model.gravity.linear = np.array(TILTED)
    data = model.createData()
    q = random_q(robot, rng, 20)
    ours = gravity_torques(robot, q, robot.masses, payload.mass, payload.com, TILTED)
    theirs = np.stack([-pin.computeGeneralizedGravity(model, data, qi) for qi in q])
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9)


# --- the UR masses -------------------------------------------------------------------------------
#: Universal Robots' published standard-DH tables with the link masses (kg) and centres of mass
#: (m, standard-DH frame of each link) of the CB-series UR5 and UR10, as the UR support article
#: "DH parameters for calculations of kinematics and dynamics" lists them.
UR_DH = {
    "ur5": {
        "a": [0, -425, -392.25, 0, 0, 0],
        "alpha": [90, 0, 0, 90, -90, 0],
        "d": [89.159, 0, 0, 109.15, 94.65, 82.3],
        "mass": [3.7, 8.393, 2.33, 1.219, 1.219, 0.1879],
        "com": [[0, -0.02561, 0.00193], [0.2125, 0, 0.11336], [0.15, 0, 0.0265],
                [0, -0.0018, 0.01634], [0, 0.0018, 0.01634], [0, 0, -0.001159]],
    },
    "ur10": {
        "a": [0, -612, -572.3, 0, 0, 0],
        "alpha": [90, 0, 0, 90, -90, 0],
        "d": [127.3, 0, 0, 163.941, 115.7, 92.2],
        "mass": [7.1, 12.7, 4.27, 2.0, 2.0, 0.365],
        "com": [[0.021, 0, 0.027], [0.38, 0, 0.158], [0.24, 0, 0.068],
                [0, 0.007, 0.018], [0, 0.007, 0.018], [0, 0, -0.026]],
    },
}  # fmt: skip


def _dh_frames(table: dict[str, list], q: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """World-from-link transforms (n_poses, 6, 4, 4) of a standard-DH chain:
    ``T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, written out plainly."""
    out = np.empty((q.shape[0], 6, 4, 4))
    for p, qp in enumerate(q):
        T = np.eye(4)
        for i in range(6):
            ct, st = np.cos(qp[i]), np.sin(qp[i])
            al = np.radians(table["alpha"][i])
            ca, sa = np.cos(al), np.sin(al)
            A = np.array([[ct, -st * ca, st * sa, table["a"][i] * ct],
                          [st, ct * ca, -ct * sa, table["a"][i] * st],
                          [0.0, sa, ca, table["d"][i]],
                          [0.0, 0.0, 0.0, 1.0]])  # fmt: skip
            T = T @ A
            out[p, i] = T
    return out


@pytest.mark.parametrize("name", ["ur5", "ur10"])
def test_ur_centres_of_mass_agree_with_the_standard_dh_model(
    name: str, rng: np.random.Generator
) -> None:
    robot = load_robot(name)
    table = UR_DH[name]
    assert [m.mass for m in robot.masses] == table["mass"]
    assert "Universal Robots" in robot.mass_source
    q = rng.uniform(-np.pi, np.pi, (40, 6))
    dh = _dh_frames(table, q)
    # the same flange: robcal's frame 0 is the DH base (no constant transform between them)
    np.testing.assert_allclose(forward(robot, q), dh[:, -1], atol=1e-9)
    R, o = frames(robot, q)
    for i, link in enumerate(robot.masses):
        com_dh = np.array(table["com"][i]) * 1000.0
        world_dh = np.einsum("pij,j->pi", dh[:, i, :3, :3], com_dh) + dh[:, i, :3, 3]
        world_mdh = np.einsum("pij,j->pi", R[:, i], link.com) + o[:, i]
        np.testing.assert_allclose(world_mdh, world_dh, atol=1e-9, err_msg=f"{name} link {i + 1}")


def test_ur5_torques_are_plausible() -> None:
    """UR5 zero pose: the arm stretched out along -x of the base. Joint 2's axis is -y there, so
    the weight of links 2..6 at distances L_k out turns it by +sum m_k g L_k."""
    robot = load_robot("ur5")
    q = np.zeros((1, 6))
    tau = gravity_torques(robot, q, robot.masses)[0]
    R, o = frames(robot, q)
    np.testing.assert_allclose(R[0, 1, :, 2], [0.0, -1.0, 0.0], atol=1e-15)
    x = [float(o[0, k, 0] + R[0, k, 0] @ m.com) for k, m in enumerate(robot.masses)]
    L = -np.array(x[1:])  # mm out along -x of links 2..6 (axis 2 passes through x = 0)
    assert np.all(L > 0)
    m = np.array([m.mass for m in robot.masses[1:]])
    assert tau[1] == pytest.approx(9.80665 * float(m @ L) * 1e-3, rel=1e-12)
    assert tau[0] == 0.0  # a vertical axis feels no gravity torque
    assert 30.0 < tau[1] < 70.0  # ~ 14 kg with its centre ~ 0.35 m out


# --- lumped masses and the API ------------------------------------------------------------------
def test_lumped_masses_sit_midway_between_joint_origins(rng: np.random.Generator) -> None:
    robot = perturbed(load_robot("er20_c10"), rng, beta=True)
    masses = lumped_masses(robot, [60, 40, 30, 15, 5, 2])
    q = random_q(robot, rng, 10)
    R, o = frames(robot, q)
    for i, link in enumerate(masses):
        world = np.einsum("pij,j->pi", R[:, i], link.com) + o[:, i]
        target = o[:, -1] if i == robot.n_joints - 1 else 0.5 * (o[:, i] + o[:, i + 1])
        np.testing.assert_allclose(world, target, atol=1e-9)


def test_payload_alone_and_defaults() -> None:
    robot = load_robot("er20_c10")
    q = np.radians([[10.0, 20.0, -15.0, 30.0, 40.0, 0.0]])
    none = gravity_torques(robot, q)
    assert np.array_equal(none, np.zeros((1, 6)))
    tau = gravity_torques(robot, q, (), 20.0, [0.0, 0.0, 100.0])
    assert np.array_equal(gravity_torques(robot, q, (), [20.0], [[0.0, 0.0, 100.0]]), tau)
    # the payload's centre on the flange axis has no moment about joint 6
    assert abs(tau[0, 5]) < 1e-12 and abs(tau[0, 1]) > 100.0
    assert np.array_equal(gravity_torques(robot, q, (), 20.0, None, GRAVITY),
                          gravity_torques(robot, q, (), 20.0))  # fmt: skip


def test_point_masses_are_values_and_refuse_bad_input() -> None:
    a, b = LinkMass(2.0, [1.0, 2.0, 3.0]), LinkMass(2.0, (1.0, 2.0, 3.0))
    assert a == b and hash(a) == hash(b) and a != LinkMass(2.0, [1.0, 2.0, 3.5])
    assert Payload(2.0, [1.0, 2.0, 3.0]) != a
    with pytest.raises(InputError, match="link mass must be a finite mass of 0 kg or more"):
        LinkMass(-1.0, [0, 0, 0])
    with pytest.raises(InputError, match=r"payload centre of mass has 2 values, expected 3"):
        Payload(1.0, [0, 0])
    robot = load_robot("er20_c10")
    q = np.zeros((2, 6))
    with pytest.raises(InputError, match="3 link masses for a robot of 6 joints"):
        gravity_torques(robot, q, lumped_masses(robot, [1.0] * 6)[:3])
    with pytest.raises(InputError, match="payload mass of pose 1 is -2 kg"):
        gravity_torques(robot, q, (), [1.0, -2.0])
    with pytest.raises(InputError, match=r"payload centre of mass has shape \(3, 3\)"):
        gravity_torques(robot, q, (), 1.0, np.zeros((3, 3)))
    with pytest.raises(InputError, match="robot 'er20_c10' has 2 link masses for 6 joints"):
        replace(robot, masses=lumped_masses(robot, [1.0] * 6)[:2])


def _frames_by_matrices(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every MDH frame by 4x4 matrix products, Rot(x, alpha) Trans(x, a) Rot(y, beta)
    Rot(z, theta + q) Trans(z, d) (the routine robcal.gravity used before it took the kernels')."""
    import math

    from robcal.rotations import rpy_matrix

    n_poses, n = q.shape
    R = np.broadcast_to(rpy_matrix(*robot.base[3:]), (n_poses, 3, 3)).copy()
    o = np.broadcast_to(robot.base[:3], (n_poses, 3)).copy()
    rotations, origins = np.empty((n_poses, n, 3, 3)), np.empty((n_poses, n, 3))
    for j in range(n):
        o += robot.a[j] * R[:, :, 0]
        ca, sa = math.cos(robot.alpha[j]), math.sin(robot.alpha[j])
        cb, sb = math.cos(robot.beta[j]), math.sin(robot.beta[j])
        Rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
        Ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
        ang = q[:, j] + robot.theta[j]
        c, s = np.cos(ang), np.sin(ang)
        Rz = np.zeros((n_poses, 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
        R = R @ (Rx @ Ry) @ Rz
        o += robot.d[j] * R[:, :, 2]
        rotations[:, j], origins[:, j] = R, o
    return rotations, origins


def test_frames_agree_with_the_matrix_products(rng: np.random.Generator) -> None:
    """frames() runs on the kinematics kernel; every frame, not only the flange, matches an
    independent product of the MDH matrices (perturbed geometry, Hayati beta, turned base)."""
    for name in ("er20_c10", "ur5", "puma560"):
        robot = perturbed(load_robot(name), rng, beta=True)
        q = random_q(robot, rng, 40)
        R, o = frames(robot, q)
        R_ref, o_ref = _frames_by_matrices(robot, q)
        np.testing.assert_allclose(R, R_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(o, o_ref, rtol=0, atol=1e-9)
