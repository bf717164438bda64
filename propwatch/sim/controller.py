"""A PX4-like multicopter controller (v1.13 structure), vectorised over flights.

Rates as in PX4: the rate loop and mixer every control step (666 Hz here), the attitude loop
every other step, the vertical speed loop at about 100 Hz (the caller picks the divisions).

- Gyro low-pass (``IMU_GYRO_CUTOFF``, second-order Butterworth) feeds the rate loop; the
  D term uses the derivative of the raw gyro low-passed at ``IMU_DGYRO_CUTOFF``, as PX4's
  ``vehicle_angular_acceleration``.
- Attitude: quaternion error ``conj(q) * q_sp`` times the ``MC_*_P`` gains (the setpoint
  quaternion comes from the pilot's roll, pitch and integrated yaw rate), plus the yaw rate as
  feed-forward, limited to the ``MC_*RATE_MAX`` rates. The attitude estimate is the
  true attitude (no estimator is simulated).
- Rate: P, I (clamped at ``MC_*_INT_LIM``, frozen while the mixer saturates) and D; the output is
  the normalised torque command in [-1, 1] that PX4 logs (``vehicle_torque_setpoint``).
- Vertical: a velocity P-I loop (PX4 altitude mode) around the hover thrust, tilt-compensated;
  the output is the normalised thrust command in [0, 1].
- Mixer: the Vehicle's mixer; roll and pitch first, thrust shifted to keep them inside [0, 1]
  (PX4 without air-mode), then yaw, then clipping.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from propwatch.sim.dynamics import GRAVITY, quat_conj_mul
from propwatch.sim.params import SimParams
from propwatch.vehicle import Vehicle


class Biquad:
    """Second-order Butterworth low-passes in transposed direct form II, one cutoff per column."""

    def __init__(self, cutoffs_hz: list[float], fs: float, rows: int) -> None:
        coeffs = [signal.butter(2, fc, fs=fs) for fc in cutoffs_hz]
        b = np.array([c[0] for c in coeffs])  # (k, 3)
        a = np.array([c[1] for c in coeffs])
        self.b0, self.b1, self.b2 = b[:, 0], b[:, 1], b[:, 2]
        self.a1, self.a2 = a[:, 1], a[:, 2]
        self.z1 = np.zeros((rows, len(cutoffs_hz)))
        self.z2 = np.zeros((rows, len(cutoffs_hz)))

    def reset(self, x: np.ndarray) -> None:
        """Start at steady state for input ``x``."""
        self.z1 = x * (1.0 - self.b0)
        self.z2 = x * (self.b2 - self.a2)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        y = self.b0 * x + self.z1
        self.z1 = self.b1 * x - self.a1 * y + self.z2
        self.z2 = self.b2 * x - self.a2 * y
        return y


class Controller:
    """Attitude, rate and vertical-speed control plus mixing for B flights at ``fs`` Hz."""

    def __init__(self, vehicle: Vehicle, p: SimParams, b: int, fs: float) -> None:
        self.dt = 1.0 / fs
        self.mixer_rp = np.ascontiguousarray(vehicle.mixer[:, :2].T)
        self.mixer_yaw = vehicle.mixer[:, 2].copy()
        self.att_p = np.array([p.att_p_roll, p.att_p_pitch, p.att_p_yaw])
        self.rate_p = np.array([p.rate_p_rp, p.rate_p_rp, p.rate_p_yaw])
        self.rate_i_dt = np.array([p.rate_i_rp, p.rate_i_rp, p.rate_i_yaw]) / fs
        self.rate_d = np.array([p.rate_d_rp, p.rate_d_rp, 0.0])
        self.int_lim = p.rate_int_lim
        self.rate_max = np.radians([p.rate_max_rp_deg_s, p.rate_max_rp_deg_s, p.rate_max_yaw_deg_s])
        self.vz_p, self.vz_i = p.vz_p, p.vz_i
        self.hover = p.hover_thrust(vehicle.n_rotors)
        self.omega_idle, self.omega_span = p.omega_idle, p.omega_max - p.omega_idle
        # One filter bank for both: columns 0-2 the gyro at IMU_GYRO_CUTOFF, 3-5 its derivative
        # at IMU_DGYRO_CUTOFF (one call instead of two: this runs every control step).
        self.filters = Biquad([p.gyro_cutoff_hz] * 3 + [p.dgyro_cutoff_hz] * 3, fs, b)
        self._filter_in = np.zeros((b, 6))
        self.prev_gyro = np.zeros((b, 3))
        self.integ = np.zeros((b, 3))
        self.vz_integ = np.zeros(b)
        self.saturated = np.zeros((b, 1), bool)
        self.rate_sp = np.zeros((b, 3))
        self.thrust = np.full(b, self.hover)

    def attitude(self, q: np.ndarray, q_sp: np.ndarray, yaw_rate_sp: np.ndarray) -> None:
        """Attitude loop: body-frame error of the setpoint quaternion -> rate setpoint."""
        qe = quat_conj_mul(q, q_sp)
        rate_sp = np.copysign(2.0, qe[:, :1]) * qe[:, 1:] * self.att_p
        rate_sp[:, 2] += yaw_rate_sp
        self.rate_sp = np.minimum(np.maximum(rate_sp, -self.rate_max), self.rate_max)

    def vertical(self, tilt_cos: np.ndarray, vz: np.ndarray, vz_sp: np.ndarray, dt: float) -> None:
        """Vertical speed loop (NED, down positive) -> tilt-compensated thrust command."""
        ev = vz_sp - vz
        self.vz_integ = np.minimum(np.maximum(self.vz_integ + (self.vz_i * dt) * ev, -0.5 * GRAVITY), 0.5 * GRAVITY)
        acc_sp = self.vz_p * ev + self.vz_integ
        thrust = self.hover * (1.0 - acc_sp * (1.0 / GRAVITY)) / np.maximum(tilt_cos, 0.5)
        self.thrust = np.minimum(np.maximum(thrust, 0.05), 0.95)

    def rate(self, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate loop and mixer, every control step: torque command (B, 3) and motor outputs (B, n).

        np.minimum/np.maximum instead of np.clip: the same result with less call overhead on
        these small arrays.
        """
        x = self._filter_in  # gyro, then its derivative
        x[:, :3] = gyro
        np.subtract(gyro, self.prev_gyro, out=x[:, 3:])
        x[:, 3:] *= 1.0 / self.dt
        filtered = self.filters(x)
        self.prev_gyro = gyro
        e = self.rate_sp - filtered[:, :3]
        integ = np.minimum(np.maximum(self.integ + self.rate_i_dt * e, -self.int_lim), self.int_lim)
        self.integ = np.where(self.saturated, self.integ, integ)
        torque = self.rate_p * e + self.integ - self.rate_d * filtered[:, 3:]
        torque = np.minimum(np.maximum(torque, -1.0), 1.0)
        # Mixer: roll and pitch, thrust shifted to keep them in range, then yaw, then clipping.
        u = torque[:, :2] @ self.mixer_rp
        u += self.thrust[:, None]
        hi = u.max(axis=1) - 1.0
        lo = -u.min(axis=1)
        shift = np.where(hi > 0, np.where(lo > 0, (lo - hi) * 0.5, -hi), np.maximum(lo, 0.0))
        u += shift[:, None]
        u += torque[:, 2:3] * self.mixer_yaw
        self.saturated = ((u > 1.0) | (u < 0.0)).any(axis=1, keepdims=True)
        return torque, np.minimum(np.maximum(u, 0.0), 1.0)

    def rotor_command(self, u: np.ndarray) -> np.ndarray:
        """Motor outputs -> commanded rotor speeds (rad/s): a linear speed-per-throttle ESC."""
        return self.omega_idle + self.omega_span * u

    def start(self, gyro: np.ndarray, torque0: np.ndarray, thrust0: np.ndarray) -> None:
        """Start in trim: filters settled on ``gyro``, integrators holding ``torque0`` and ``thrust0``."""
        self.filters.reset(np.concatenate([gyro, np.zeros_like(gyro)], axis=1))
        self.prev_gyro = gyro.copy()
        self.integ = np.clip(torque0, -self.int_lim, self.int_lim)
        self.thrust = thrust0.copy()
        self.vz_integ = GRAVITY * (1.0 - thrust0 / self.hover)
