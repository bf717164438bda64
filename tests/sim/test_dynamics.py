"""Rigid-body helpers and the closed-form sub-steps against explicit references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from propwatch.sim.dynamics import Body, quat_conj_mul, quat_from_euler, quat_mul, quat_to_euler, rotation
from propwatch.sim.params import F450
from propwatch.vehicle import PRESETS


def _unit(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quaternion_helpers_match_scipy():
    rng = np.random.default_rng(3)
    a, b = _unit(rng, 6), _unit(rng, 6)
    ra, rb = Rotation.from_quat(a[:, [1, 2, 3, 0]]), Rotation.from_quat(b[:, [1, 2, 3, 0]])
    ab = (ra * rb).as_quat()[:, [3, 0, 1, 2]]
    m = quat_mul(a, b)
    assert np.allclose(m * np.sign(m[:, :1]), ab * np.sign(ab[:, :1]))
    assert np.allclose(rotation(a), ra.as_matrix())
    c = quat_conj_mul(a, b)
    assert np.allclose(Rotation.from_quat(c[:, [1, 2, 3, 0]]).as_matrix(), (ra.inv() * rb).as_matrix())
    e = np.array([[0.2, -0.3, 1.1]])
    q = quat_from_euler(e[:, 0], e[:, 1], e[:, 2])
    assert np.allclose(rotation(q)[0], Rotation.from_euler("ZYX", e[0, ::-1]).as_matrix())
    assert np.allclose(quat_to_euler(q), e)


def test_closed_form_substeps_equal_explicit_euler_steps():
    veh = PRESETS["paper-quad"]
    rng = np.random.default_rng(1)
    kt = F450.kt * rng.uniform(0.8, 1.0, (3, 4))
    kq = F450.kq * rng.uniform(0.8, 1.0, (3, 4))
    dt, m = 1 / 1998, 3
    body = Body(veh, F450, kt, kq, dt)
    body.set_substeps(m)
    body.wr = rng.uniform(400, 600, (3, 4))
    body.w = rng.normal(0, 0.5, (3, 3))
    cmd = rng.uniform(300, 700, (3, 4))
    ext = rng.normal(0, 0.01, (3, 3))
    # explicit Euler, written out: motor lag, thrust/torque, body rate, rotor angle
    wr, w, psi = body.wr.copy(), body.w.copy(), body.psi.copy()
    alpha = 1 - np.exp(-dt / F450.motor_tau_s)
    xy, spin = veh.rotor_xy, veh.spin
    inertia = np.array([F450.ixx, F450.iyy, F450.izz])
    ws, thrusts = [], []
    for _ in range(m):
        wr = wr + (cmd - wr) * alpha
        t, q = kt * wr**2, kq * wr**2
        moment = np.stack([-(t * xy[:, 1]).sum(1), (t * xy[:, 0]).sum(1), -(q * spin).sum(1)], axis=1)
        w = w + (moment + ext) / inertia * dt
        psi = psi + wr * dt
        ws.append(w)
        thrusts.append(t.sum(1))
    w_mean, thrust_mean = body.control_step(cmd, ext, m)
    assert np.allclose(body.wr, wr, rtol=1e-12)
    assert np.allclose(body.w, w, rtol=1e-10)
    assert np.allclose(body.psi, psi, rtol=1e-12)
    assert np.allclose(w_mean, np.mean(ws, axis=0), rtol=1e-10)
    assert np.allclose(thrust_mean, np.mean(thrusts, axis=0), rtol=1e-12)


def test_level_hover_holds_velocity_and_reads_minus_g():
    veh = PRESETS["paper-quad"]
    kt = np.full((1, 4), F450.kt)
    body = Body(veh, F450, kt, np.full((1, 4), F450.kq), 1 / 1998)
    weight = 1.5 * 9.80665
    body.translate(np.array([weight]), None, 1 / 111)
    assert body.specific_force(np.array([weight]))[0] == pytest.approx([0.0, 0.0, -9.80665])
    assert np.allclose(body.v, 0.0, atol=1e-12)
    # rolled 30 degrees right with the same thrust: the thrust tilts to the right (+y, east)
    # and its vertical part no longer carries the weight (sinks, +z down)
    c, s = np.cos(np.pi / 12), np.sin(np.pi / 12)
    body.q = np.array([[c, s, 0.0, 0.0]])
    body.translate(np.array([weight]), None, 0.1)
    assert body.v[0, 1] > 0 and body.v[0, 2] > 0
