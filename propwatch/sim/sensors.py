"""What the IMU sees and how PX4 logs it.

**Vibration.** Each rotor's 1/rev excitation (mass imbalance force ``U w^2`` in the rotor
plane, rotating with the rotor; the blades' thrust difference as a rotating hub moment; the
flapping of slit blades) and its 2/rev blade-passing force reach the IMU through the frame,
not as the rigid-body response: the F450's arms and the controller's mount make the IMU shake
several times more than a rigid body would. The frame is one damped mode
``H(f) = 1 / (1 - (f/fn)^2 + 2 j zeta f/fn)`` with a gain per output axis (see
:mod:`propwatch.sim.params` for the calibration against the real log):

    acc  = G_acc  * H(f) * (F + kappa (F . t) z) / m
    gyro = G_gyro * H(f) * I^-1 (p x F + M) / (j w),   G_gyro,z = |G_gyro,z| e^{j phi_z}

with ``F``, ``M`` the hub force and moment phasors, ``p`` the hub position, ``t`` the in-plane
unit vector across the arm and ``kappa`` the arm-torsion coupling into the vertical. ``t`` turns
with the rotor's spin (``t = spin * z x arm``): a frame of mirror-symmetric arms has no other
handedness, so the vehicle stays mirror-symmetric (a rotor and its mirror image across the
x-z plane, which spins the other way, shake the IMU as mirror images); with ``t = z x arm``
for every arm, a cw and a ccw rotor put the 1/rev roll/pitch energy on different axes
(rotor-1 damage roll-heavy, rotor-2 damage pitch-heavy), which only a rotation reproduces.
Phasors rotate with the rotor angle ``psi`` (``e^{j psi}``, with ``(1, -j spin, 0)`` the
in-plane direction), so a rotor's vibration frequency is its speed, and a speed change moves
its peak.

The phases between the axes are calibrated on two real F450 flights with rotor 1 damaged (the
ULog of propeller 13 and the CSV of propeller 12 rotated back; ``benchmarks/check_phase.py``).
Their in-band 1/rev correlations agree in sign on all eight pairs of the cross block, and are
those of a rigid body shaken by the in-plane force at the hub except for two things, which the
model takes from them: the yaw rate leads the rigid body's by ``phi_z`` = 90 degrees (a frame
torsion mode near the rotor frequency: at resonance the rate is in phase with the torque), and
the vertical shake is a local flex at the mount with ``t``'s sign as above (acc z against acc x
+0.86 in the real log), which moves the IMU but puts no moment on the body.

**Broadband vibration**: a flat low-passed floor plus a band around a frame mode, scaled with
the mean rotor thrust.

**Sensor noise**: white, at the datasheet densities, sampled at the internal rate.

**Logging**: PX4 integrates the IMU between publications and ``sensor_combined`` carries the
mean over each logging interval; :func:`px4_average` takes means of ``PHYS_PER_LOG`` internal
samples, so vibration above 111 Hz aliases into the log, as in a real log. A vehicle whose flight
controller low-passes the IMU and logs the newest sample (the Crazyflie: ``imu_lpf_*_hz`` in its
parameters) is logged by :class:`LowPassSampler` instead.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from scipy import signal

from propwatch.errors import InvalidValueError
from propwatch.sim.damage import AERO_RADIUS_FRACTION, FLAP_BANDWIDTH_HZ, RotorSet
from propwatch.sim.params import PX4_LOG_HZ, SimParams
from propwatch.vehicle import Vehicle

#: sensor_combined rate of the paper's Pixhawk (Hz) and internal samples per logged sample.
LOG_HZ = PX4_LOG_HZ
PHYS_PER_LOG = 9
PHYS_HZ = LOG_HZ * PHYS_PER_LOG  # 1998 Hz


@dataclass(frozen=True)
class VibrationModel:
    """Complex output coefficients per flight and rotor, (B, n, 3) each; see the module docstring."""

    acc1: np.ndarray  # 1/rev, multiplied by H(f) w^2 e^{j psi}
    gyro1: np.ndarray  # 1/rev, multiplied by H(f) w e^{j psi} / j
    acc_flap: np.ndarray  # 1/rev flapping part, also multiplied by the flap envelope
    gyro_flap: np.ndarray
    acc2: np.ndarray  # 2/rev, multiplied by H(2f) w^2 e^{2j psi}
    gyro2: np.ndarray  # 2/rev, multiplied by H(2f) w e^{2j psi} / (2j)
    mode_hz: float
    damping: float

    def select(self, i: int) -> VibrationModel:
        """The model of flight ``i`` alone (batch of one)."""
        pick = slice(i, i + 1)
        return VibrationModel(
            self.acc1[pick], self.gyro1[pick], self.acc_flap[pick], self.gyro_flap[pick],
            self.acc2[pick], self.gyro2[pick], self.mode_hz, self.damping,
        )

    def _h(self, f: np.ndarray) -> np.ndarray:
        r = f * (1.0 / self.mode_hz)
        return 1.0 / (1.0 - r * r + (2j * self.damping) * r)

    def gyro_1rev(self, wr: np.ndarray, psi: np.ndarray, env: np.ndarray | None) -> np.ndarray:
        """The 1/rev part of :meth:`gyro` for one time step, (B, n) -> (B, 3): what the controller
        loop needs (the 2/rev part, above 150 Hz, is left out there: the 40 Hz gyro filter
        removes it)."""
        r = wr * (1.0 / (2 * np.pi * self.mode_hz))
        one = wr * np.exp(1j * psi) / (1.0 - r * r + (2j * self.damping) * r)
        coeff = self.gyro1 if env is None else self.gyro1 + env[:, None, None] * self.gyro_flap
        return np.matmul(one[:, None, :], coeff)[:, 0].real

    def outputs(self, wr: np.ndarray, psi: np.ndarray, env: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Vibration acceleration and angular rate, (T, 3) each, of a one-flight model
        (:meth:`select`) for rotor speeds and angles (T, n) and the flap envelope (T,) or None."""
        f = wr * (1.0 / (2 * np.pi))
        rot = np.exp(1j * psi)
        one = self._h(f) * wr * rot  # gyro scaling; acc gets another factor wr
        two = self._h(2 * f) * wr * (rot * rot)
        one_a, two_a = one * wr, two * wr
        acc = one_a @ self.acc1[0] + two_a @ self.acc2[0]
        gyro = one @ self.gyro1[0] + two @ self.gyro2[0]
        if env is not None:
            acc += (one_a * env[:, None]) @ self.acc_flap[0]
            gyro += (one * env[:, None]) @ self.gyro_flap[0]
        return acc.real, gyro.real


def vibration_model(vehicle: Vehicle, p: SimParams, rotors: RotorSet) -> VibrationModel:
    """Output coefficients for a batch of flights (see the module docstring)."""
    n = vehicle.n_rotors
    spin = vehicle.spin.astype(float)
    xy = vehicle.rotor_xy
    pos = np.column_stack([xy, np.full(n, -p.hub_height_m)])  # hub above the centre of mass
    arm = xy / np.linalg.norm(xy, axis=1, keepdims=True)
    across = spin[:, None] * np.column_stack([-arm[:, 1], arm[:, 0], np.zeros(n)])
    inplane = np.stack([np.ones(n), -1j * spin, np.zeros(n)], axis=1)  # (n, 3)
    hub_moment_dir = np.stack([1j * spin, np.ones(n), np.zeros(n)], axis=1)
    z = np.array([0.0, 0.0, 1.0])
    inv_i = 1.0 / np.array([p.ixx, p.iyy, p.izz])
    g_acc = np.array([p.frame_acc_gain_xy, p.frame_acc_gain_xy, p.frame_acc_gain_z])
    g_gyro = np.array([p.frame_gyro_gain_xy, p.frame_gyro_gain_xy, p.frame_gyro_gain_z * np.exp(1j * np.radians(p.frame_gyro_z_phase_deg))])
    r_c = AERO_RADIUS_FRACTION * p.prop_radius_m

    def outputs(force: np.ndarray, moment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # force, moment: (B, n, 3) complex phasors per unit w^2
        mount = p.frame_acc_z_coupling * np.einsum("bnk,nk->bn", force, across)[..., None] * z  # no moment
        acc = g_acc * (force + mount) / p.mass_kg
        gyro = g_gyro * inv_i * (np.cross(pos[None], force) + moment) / 1j
        return acc, gyro

    zeros = np.zeros((*rotors.kt.shape, 3), complex)
    f1 = rotors.imbalance[..., None] * inplane
    m1 = (r_c * rotors.kt * rotors.aero)[..., None] * hub_moment_dir
    acc1, gyro1 = outputs(f1, m1)
    # flapping is mostly out of the rotor plane: a vertical 1/rev force and the hub moment of the
    # blades lifting unequally, plus a smaller in-plane dynamic imbalance
    ff = rotors.flap_imbalance[..., None] * inplane + (rotors.kt * rotors.flap_thrust)[..., None] * z
    mf = (r_c * rotors.kt * rotors.flap_thrust)[..., None] * hub_moment_dir
    acc_f, gyro_f = outputs(ff, mf)
    f2 = (rotors.kt * rotors.blade_pass)[..., None] * z
    acc2, gyro2 = outputs(f2, zeros)
    return VibrationModel(acc1, gyro1, acc_f, gyro_f, acc2, gyro2 / 2, p.frame_mode_hz, p.frame_damping)


class FlapEnvelope:
    """Unit-rms complex narrowband envelope (first-order, FLAP_BANDWIDTH_HZ) at the internal rate,
    handed out block after block (the filter's state carried, so the blocks join into the
    envelope one call over the whole flight would give)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        a = np.exp(-2 * np.pi * FLAP_BANDWIDTH_HZ / PHYS_HZ)
        self._b, self._a = [np.sqrt(1 - a * a)], [1.0, -a]
        self._zi = np.zeros(1, np.complex128)

    def next(self, n: int) -> np.ndarray:
        """The next ``n`` internal samples, (n,) complex."""
        white = self.rng.standard_normal((n, 2)).view(np.complex128)[:, 0]
        env, self._zi = signal.lfilter(self._b, self._a, white / np.sqrt(2), zi=self._zi)
        return env


#: Internal samples the broadband generator draws at a time while it measures the flight's rms.
_STATS_BLOCK = 1 << 16


class Broadband:
    """Broadband airframe vibration at hover, (n, 6) float32 for a flight of ``n`` internal
    samples: acc xyz (m/s^2) then gyro xyz (rad/s), handed out block after block.

    Two parts (prop wash and motor ripple): a flat floor, white noise low-passed at
    ``broadband_cutoff_hz``, and the frame's response to it, white noise through a damped mode at
    ``broadband_mode_hz`` (the real log's spectrum rises from 30 Hz towards the rotor peaks). Each
    part is scaled to its rms over the whole flight, so the generator runs through the flight's
    random numbers twice first (means, then variances, summed row after row as ``np.std`` sums),
    then a third time as it hands the blocks out: memory stays a block's, the values are those of
    the whole flight generated at once.
    """

    def __init__(self, rng: np.random.Generator, n: int, p: SimParams) -> None:
        self.n = int(n)
        self._flat_rms = np.array([p.broadband_acc_m_s2] * 2 + [p.broadband_acc_z_m_s2] + [p.broadband_gyro_rad_s] * 3)
        # the frame's vertical response is stronger (acc z) and its yaw response far weaker (gyro z),
        # as in the real log's spectra
        self._mode_rms = np.array([1.0, 1.0, 2.0, 1.0, 1.0, 0.15]) * np.repeat(
            [p.broadband_mode_acc_m_s2, p.broadband_mode_gyro_rad_s], 3
        )
        a = np.exp(-2 * np.pi * p.broadband_cutoff_hz / PHYS_HZ)
        wn = 2 * np.pi * p.broadband_mode_hz
        mode = signal.bilinear([2 * p.broadband_mode_damping * wn, 0.0], [1.0, 2 * p.broadband_mode_damping * wn, wn * wn], fs=PHYS_HZ)
        self._filters = (([np.sqrt(1 - a * a)], [1.0, -a]), mode)
        # the mode part's draws follow all of the flat part's in the generator's stream
        start = copy.deepcopy(rng)
        flat_sum = self._sum(rng, 0, None)
        middle = copy.deepcopy(rng)
        mode_sum = self._sum(rng, 1, None)  # leaves ``rng`` where one whole draw would
        flat_std = np.sqrt(self._sum(copy.deepcopy(start), 0, flat_sum / self.n) / self.n)
        mode_std = np.sqrt(self._sum(copy.deepcopy(middle), 1, mode_sum / self.n) / self.n)
        self._scale = (self._flat_rms / flat_std, self._mode_rms / mode_std)
        self._rngs = (start, middle)
        self._zi = [np.zeros((len(f[1]) - 1, 6)) for f in self._filters]
        self._at = 0

    def _sum(self, rng: np.random.Generator, part: int, mean: np.ndarray | None) -> np.ndarray:
        """Sum over the flight of part ``part``'s filtered noise (``mean`` None) or of its squared
        deviations from ``mean``, row after row."""
        b, a = self._filters[part]
        zi = np.zeros((len(a) - 1, 6))
        total = np.zeros(6)
        for lo in range(0, self.n, _STATS_BLOCK):
            y, zi = signal.lfilter(b, a, rng.standard_normal((min(_STATS_BLOCK, self.n - lo), 6)), axis=0, zi=zi)
            if mean is not None:
                y = y - mean
                y = y * y
            total = np.add.reduce(np.concatenate([total[None], y]), axis=0)
        return total

    def next(self, n: int) -> np.ndarray:
        """The next ``n`` internal samples, (n, 6) float32."""
        n = min(int(n), self.n - self._at)
        out = []
        for part, (b, a) in enumerate(self._filters):
            y, self._zi[part] = signal.lfilter(b, a, self._rngs[part].standard_normal((n, 6)), axis=0, zi=self._zi[part])
            out.append(y)
        self._at += n
        return (out[0] * self._scale[0] + out[1] * self._scale[1]).astype(np.float32)


def sensor_noise(rng: np.random.Generator, n: int, p: SimParams) -> np.ndarray:
    """White IMU noise at the datasheet densities sampled at PHYS_HZ, (n, 6)."""
    scale = np.sqrt(PHYS_HZ / 2) * np.repeat([p.acc_noise_density, p.gyro_noise_density], 3)
    return rng.standard_normal((n, 6)) * scale


def log_edges(rate_hz: float, n_phys: int) -> np.ndarray:
    """The logging intervals of a logger at ``rate_hz`` over ``n_phys`` internal samples: interval
    ``k`` is internal samples [edges[k], edges[k + 1]), edges[k] = round(k * PHYS_HZ / rate)."""
    return np.rint(np.arange(int(n_phys * rate_hz / PHYS_HZ) + 1) * (PHYS_HZ / rate_hz)).astype(np.int64)


class IntervalMeans:
    """Means of a signal at the internal rate over the logging intervals of a logger at any
    ``rate_hz`` (at most the internal rate; see :func:`log_edges`), fed chunk after chunk.
    Running sums carry the intervals that straddle chunks."""

    def __init__(self, rate_hz: float, n_phys: int, width: int) -> None:
        self.edges = log_edges(rate_hz, n_phys)
        self.out = np.empty((self.edges.size - 1, width))
        self._sum = np.zeros(width)  # sum of the samples before the chunk being fed
        self._at = 0  # internal samples fed
        self._sums: list[np.ndarray] = []  # running sum at each edge reached so far
        self._next = 0  # the next edge to reach

    def feed(self, x: np.ndarray) -> None:
        lo, hi = self._at, self._at + x.shape[0]
        running = np.concatenate([self._sum[None], self._sum + np.cumsum(x, axis=0)])  # sums at lo .. hi
        k1 = int(np.searchsorted(self.edges, hi, side="right"))
        for k in range(self._next, k1):
            self._sums.append(running[self.edges[k] - lo])
        self._next = k1
        self._sum, self._at = running[-1], hi

    def means(self) -> np.ndarray:
        """(intervals, width): each logging interval's mean."""
        sums = np.array(self._sums)
        n = min(self.out.shape[0], sums.shape[0] - 1)
        return (sums[1 : n + 1] - sums[:n]) / np.diff(self.edges[: n + 1])[:, None]


class LowPassSampler:
    """A flight controller's IMU filter and a logger that takes its newest output: each column
    low-passed at the internal rate (second-order Butterworth, one cutoff per column, started at
    rest on the first sample) and sampled at the end of each logging interval of
    :func:`log_edges` (internal sample ``edges[k + 1] - 1``), fed chunk after chunk."""

    def __init__(self, rate_hz: float, n_phys: int, cutoffs_hz: list[float]) -> None:
        bad = [fc for fc in cutoffs_hz if not 0 < fc < PHYS_HZ / 2]
        if bad:
            raise InvalidValueError(
                f"IMU low-pass cutoffs must be between 0 and {PHYS_HZ / 2:g} Hz (half the simulator's rate), got {bad[0]!r}"
            )
        self.picks = log_edges(rate_hz, n_phys)[1:] - 1
        self.groups: list[tuple[np.ndarray, np.ndarray]] = []  # (columns, second-order sections)
        for fc in sorted(set(cutoffs_hz)):
            cols = np.flatnonzero(np.asarray(cutoffs_hz) == fc)
            self.groups.append((cols, signal.butter(2, fc, fs=PHYS_HZ, output="sos")))
        self._zi: list[np.ndarray] | None = None
        self._at = 0
        self._out: list[np.ndarray] = []

    def feed(self, x: np.ndarray) -> None:
        if self._zi is None:
            self._zi = [signal.sosfilt_zi(sos)[:, :, None] * x[0, cols] for cols, sos in self.groups]
        y = np.empty_like(x)
        for g, (cols, sos) in enumerate(self.groups):
            y[:, cols], self._zi[g] = signal.sosfilt(sos, x[:, cols], axis=0, zi=self._zi[g])
        lo, hi = self._at, self._at + x.shape[0]
        take = self.picks[(self.picks >= lo) & (self.picks < hi)]
        self._out.append(y[take - lo])
        self._at = hi

    def samples(self) -> np.ndarray:
        """(samples, width): the filtered signal at each logging instant reached."""
        return np.concatenate(self._out)


def px4_average(x: np.ndarray) -> np.ndarray:
    """Means over consecutive groups of PHYS_PER_LOG samples along axis 0 (the sensor_combined record)."""
    m = x.shape[0] // PHYS_PER_LOG
    return x[: m * PHYS_PER_LOG].reshape(m, PHYS_PER_LOG, *x.shape[1:]).mean(axis=1)
