"""Rigid-body multirotor dynamics, vectorised over a leading flight axis.

Body frame FRD, world frame NED, attitude quaternion ``(w, x, y, z)`` body -> NED. Rotor ``i``
at ``(x_i, y_i)`` makes thrust ``k_T w_i^2`` along body -z and drag torque ``k_Q w_i^2`` along
``-spin_i z``; motors follow their command with a first-order lag. Rotor speeds, body rates and
rotor angles advance at the internal rate (``control_step``); the attitude at the controller rate
(``rotate``) and the velocity at a lower rate (``translate``), which is ample for their
bandwidth and saves Python overhead.
"""

from __future__ import annotations

import numpy as np

from propwatch.sim.params import SimParams
from propwatch.vehicle import Vehicle

GRAVITY = 9.80665


def _product_tensor() -> np.ndarray:
    # out_k = sum_ij a_i b_j T[i*4 + j, k] for the Hamilton product: one outer product and one
    # matrix product instead of 16 scalar products per call (the loop calls this every step).
    t = np.zeros((4, 4, 4))
    table = {
        0: [(0, 0, 1), (1, 1, -1), (2, 2, -1), (3, 3, -1)],
        1: [(0, 1, 1), (1, 0, 1), (2, 3, 1), (3, 2, -1)],
        2: [(0, 2, 1), (1, 3, -1), (2, 0, 1), (3, 1, 1)],
        3: [(0, 3, 1), (1, 2, 1), (2, 1, -1), (3, 0, 1)],
    }
    for k, terms in table.items():
        for i, j, sgn in terms:
            t[i, j, k] = sgn
    return t.reshape(16, 4)


def _rotation_tensor() -> np.ndarray:
    # R (row-major 9) = (q q^T flattened) @ C for a unit quaternion (w, x, y, z).
    c = np.zeros((4, 4, 9))
    w, x, y, z = range(4)
    for r, terms in {
        0: [(w, w, 1), (x, x, 1), (y, y, -1), (z, z, -1)],
        1: [(x, y, 2), (w, z, -2)],
        2: [(x, z, 2), (w, y, 2)],
        3: [(x, y, 2), (w, z, 2)],
        4: [(w, w, 1), (x, x, -1), (y, y, 1), (z, z, -1)],
        5: [(y, z, 2), (w, x, -2)],
        6: [(x, z, 2), (w, y, -2)],
        7: [(y, z, 2), (w, x, 2)],
        8: [(w, w, 1), (x, x, -1), (y, y, -1), (z, z, 1)],
    }.items():
        for i, j, v in terms:
            c[i, j, r] += v
    return c.reshape(16, 9)


_PRODUCT = _product_tensor()
_ROTATION = _rotation_tensor()
_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions."""
    outer = a[..., :, None] * b[..., None, :]
    return outer.reshape(*outer.shape[:-2], 16) @ _PRODUCT


def quat_conj_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """conj(a) * b for (..., 4) quaternions."""
    return quat_mul(a * _CONJ, b)


def quat_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (rad) -> quaternion (..., 4)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """Quaternion (..., 4) -> ZYX Euler angles (..., 3) roll, pitch, yaw in rad."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (B, 3, 3) body -> NED of unit quaternions (B, 4)."""
    outer = q[:, :, None] * q[:, None, :]
    return (outer.reshape(-1, 16) @ _ROTATION).reshape(-1, 3, 3)


class Body:
    """State of B flights: attitude, body rates, velocity, rotor speeds and angles (position is
    not needed: nothing in the log depends on it)."""

    def __init__(self, vehicle: Vehicle, p: SimParams, kt: np.ndarray, kq: np.ndarray, dt: float) -> None:
        b, n = kt.shape
        self.p = p
        self.kt, self.kq = kt, kq
        self.dt = dt
        self.alpha = 1.0 - np.exp(-dt / p.motor_tau_s)
        xy = vehicle.rotor_xy
        # Per flight, (B, n, 4): moment (roll, pitch, yaw) and thrust of each rotor per unit w^2.
        # Thrust along -z at (x, y) gives moment (-y T, x T, 0); drag torque is -spin Q about z.
        self.effect = np.zeros((b, n, 4))
        self.effect[:, :, 0] = -xy[:, 1] * kt
        self.effect[:, :, 1] = xy[:, 0] * kt
        self.effect[:, :, 2] = -vehicle.spin * kq
        self.effect[:, :, 3] = kt
        self.inertia = np.array([p.ixx, p.iyy, p.izz])
        self.dt_inv_inertia = dt / self.inertia
        self.gyro_torque = np.array([p.iyy - p.izz, p.izz - p.ixx, p.ixx - p.iyy])
        self.q = np.tile([1.0, 0.0, 0.0, 0.0], (b, 1))
        self.w = np.zeros((b, 3))
        self.v = np.zeros((b, 3))
        self.wr = np.sqrt(p.weight_n / (n * kt))
        self.psi = np.zeros((b, n))
        self.drag_body = np.zeros((b, 3))
        self._sq = np.zeros((b, 3, n))
        self._dq = np.zeros((b, 4))
        self._dq[:, 0] = 1.0

    def control_step(self, wr_cmd: np.ndarray, ext_torque: np.ndarray, substeps: int) -> tuple[np.ndarray, np.ndarray]:
        """Advance rotors, rotor angles and body rates by ``substeps`` Euler steps of ``dt`` with a
        constant motor command; returns the mean body rate and mean total thrust over them.

        The motor lag makes the rotor speed after step j ``c + d beta^j`` (c the command, d the
        initial offset, beta = 1 - alpha), so the sums of squared speeds that drive the body rates
        are closed-form; this gives the same numbers as the explicit sub-steps (to rounding)
        without a Python loop per sub-step.
        """
        c = wr_cmd
        d = self.wr - c
        sq = self._sq  # (B, 3, n): c^2, c d, d^2
        np.multiply(c, c, out=sq[:, 0])
        np.multiply(c, d, out=sq[:, 1])
        np.multiply(d, d, out=sq[:, 2])
        sums = self._sub_weights @ sq  # (B, 2, n): sum_j wr_j^2 and sum_j (m - j + 1) wr_j^2
        eff = np.matmul(sums, self.effect)  # (B, 2, 4)
        w0 = self.w
        self.w = w0 + (eff[:, 0, :3] + substeps * ext_torque) * self.dt_inv_inertia
        w_mean = w0 + (eff[:, 1, :3] + self._ext_weight * ext_torque) * (self.dt_inv_inertia / substeps)
        self.psi += (substeps * c + self._s1 * d) * self.dt
        self.wr = c + self._beta_m * d
        return w_mean, eff[:, 0, 3] * (1.0 / substeps)

    def set_substeps(self, m: int) -> None:
        """Precompute the closed-form weights of :meth:`control_step` for ``m`` sub-steps."""
        beta = 1.0 - self.alpha
        j = np.arange(1, m + 1)
        s1, s2 = (beta**j).sum(), (beta ** (2 * j)).sum()
        wt = m - j + 1
        w1, w2 = (wt * beta**j).sum(), (wt * beta ** (2 * j)).sum()
        self._sub_weights = np.array([[m, 2 * s1, s2], [wt.sum(), 2 * w1, w2]])
        self._ext_weight = float(wt.sum())
        self._s1 = float(s1)
        self._beta_m = float(beta**m)

    def rotate(self, w_mean: np.ndarray, dt: float) -> None:
        """Advance the attitude by the mean body rate over ``dt``: q * [1, w dt / 2], renormalised
        (third-order accurate in w dt; 1.5 ms steps)."""
        self._dq[:, 1:] = w_mean * (0.5 * dt)
        q = quat_mul(self.q, self._dq)
        self.q = q * (1.0 / np.sqrt((q * q).sum(axis=1)))[:, None]

    def translate(self, total_thrust: np.ndarray, wind: np.ndarray | None, dt: float) -> None:
        """Advance the velocity by ``dt`` under the mean thrust, gravity and linear drag; updates
        :attr:`drag_body`, the drag's specific force in body axes."""
        rot = rotation(self.q)
        drag = (self.v if wind is None else self.v - wind) * (-self.p.drag_coeff_n_s_m / self.p.mass_kg)  # NED
        self.drag_body = np.matmul(drag[:, None, :], rot)[:, 0]  # R^T drag
        acc = drag + rot[:, :, 2] * (-total_thrust / self.p.mass_kg)[:, None]
        acc[:, 2] += GRAVITY
        self.v += acc * dt

    def specific_force(self, total_thrust: np.ndarray) -> np.ndarray:
        """What an accelerometer at the centre of mass reads (body axes, without vibration)."""
        sf = self.drag_body.copy()
        sf[:, 2] -= total_thrust * (1.0 / self.p.mass_kg)
        return sf

    def gyroscopic(self) -> np.ndarray:
        """-w x (I w) for a diagonal inertia, (B, 3)."""
        w = self.w
        return w[:, [1, 2, 0]] * w[:, [2, 0, 1]] * self.gyro_torque

