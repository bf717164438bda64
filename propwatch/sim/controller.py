"""A PX4-like multicopter controller (v1.13 structure), vectorised over flights.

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
    """Second-order Butterworth low-pass in transposed direct form II on (B, 3) signals."""

    def __init__(self, cutoff_hz: float, fs: float, shape: tuple[int, ...]) -> None:
        b, a = signal.butter(2, cutoff_hz, fs=fs)
        self.b0, self.b1, self.b2 = (float(x) for x in b)
        self.a1, self.a2 = float(a[1]), float(a[2])
        self.z1 = np.zeros(shape)
        self.z2 = np.zeros(shape)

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
        self.gyro_lpf = Biquad(p.gyro_cutoff_hz, fs, (b, 3))
        self.dgyro_lpf = Biquad(p.dgyro_cutoff_hz, fs, (b, 3))
        self.prev_gyro = np.zeros((b, 3))
        self.integ = np.zeros((b, 3))
        self.vz_integ = np.zeros(b)
        self.saturated = np.zeros((b, 1), bool)

    def step(
        self,
        gyro: np.ndarray,
        q: np.ndarray,
        q_sp: np.ndarray,
        tilt_cos: np.ndarray,
        vz: np.ndarray,
        yaw_rate_sp: np.ndarray,
        vz_sp: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control cycle: returns torque (B, 3), thrust (B,) and motor outputs (B, n) in [0, 1].

        np.minimum/np.maximum instead of np.clip: the same result with less call overhead on
        these small arrays, and this runs 40 000 times per simulated minute.
        """
        dt = self.dt
        rate = self.gyro_lpf(gyro)
        accel = self.dgyro_lpf((gyro - self.prev_gyro) * (1.0 / dt))
        self.prev_gyro = gyro
        # Attitude loop: body-frame error of the setpoint quaternion.
        qe = quat_conj_mul(q, q_sp)
        rate_sp = np.copysign(2.0, qe[:, :1]) * qe[:, 1:] * self.att_p
        rate_sp[:, 2] += yaw_rate_sp
        rate_sp = np.minimum(np.maximum(rate_sp, -self.rate_max), self.rate_max)
        # Rate loop.
        e = rate_sp - rate
        integ = np.minimum(np.maximum(self.integ + self.rate_i_dt * e, -self.int_lim), self.int_lim)
        self.integ = np.where(self.saturated, self.integ, integ)
        torque = np.minimum(np.maximum(self.rate_p * e + self.integ - self.rate_d * accel, -1.0), 1.0)
        # Vertical speed loop (NED: down is positive).
        ev = vz_sp - vz
        self.vz_integ = np.minimum(np.maximum(self.vz_integ + (self.vz_i * dt) * ev, -0.5 * GRAVITY), 0.5 * GRAVITY)
        acc_sp = self.vz_p * ev + self.vz_integ
        thrust = self.hover * (1.0 - acc_sp * (1.0 / GRAVITY)) / np.maximum(tilt_cos, 0.5)
        thrust = np.minimum(np.maximum(thrust, 0.05), 0.95)
        # Mixer: roll and pitch, thrust shifted to keep them in range, then yaw, then clipping.
        u = torque[:, :2] @ self.mixer_rp
        u += thrust[:, None]
        hi = u.max(axis=1) - 1.0
        lo = -u.min(axis=1)
        shift = np.where(hi > 0, np.where(lo > 0, (lo - hi) * 0.5, -hi), np.maximum(lo, 0.0))
        u += shift[:, None]
        u += torque[:, 2:3] * self.mixer_yaw
        self.saturated = ((u > 1.0) | (u < 0.0)).any(axis=1, keepdims=True)
        return torque, thrust, np.minimum(np.maximum(u, 0.0), 1.0)

    def rotor_command(self, u: np.ndarray) -> np.ndarray:
        """Motor outputs -> commanded rotor speeds (rad/s): a linear speed-per-throttle ESC."""
        return self.omega_idle + self.omega_span * u

    def start(self, gyro: np.ndarray, torque0: np.ndarray) -> None:
        """Start in trim: filters settled on ``gyro``, integrators holding ``torque0``."""
        self.gyro_lpf.reset(gyro)
        self.dgyro_lpf.reset(np.zeros_like(gyro))
        self.prev_gyro = gyro.copy()
        self.integ = np.clip(torque0, -self.int_lim, self.int_lim)
