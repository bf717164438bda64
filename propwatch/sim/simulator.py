"""The simulation loop: B flights at once, logged PX4-style chunk after chunk.

Rates: rotors and body rates advance at ``PHYS_HZ`` (1998 Hz, 9 per logged sample); the rate
controller runs every ``CTRL_DIV`` internal steps (666 Hz, the paper's "high logging rate"),
the attitude loop at 333 Hz, the vertical loop at 111 Hz (as PX4 runs them at different rates);
the attitude advances at 666 Hz, the velocity at 111 Hz. The loop runs in chunks of 10 s; once a
chunk is flown its recorded states are brought back to the internal rate (linear interpolation
inside a 1.5 ms controller step), the vibration, broadband and sensor noise are added there, and
``sensor_combined`` is the mean over each 1/222 s (aliasing included). Internal-rate signals
(broadband, flap envelope, noise, disturbances) are generated a chunk at a time, so memory holds
the logged flight and one chunk, not the flight at the internal rate; the flights are the same,
value for value, as if each signal were generated whole. Commands (torque, thrust, motor
outputs) and the attitude are sampled every ``CMD_DIV`` controller steps (333 Hz, like the real
log's 290-330 Hz). A vehicle with a low-pass logger (``imu_lpf_*_hz``, the Crazyflie) logs the
filtered IMU's newest sample at each logging instant and the newest commands with it, in one
record, as its firmware does. The log rate is the vehicle's ``log_hz`` unless another is asked for.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import signal
from threadpoolctl import threadpool_limits

from propwatch.errors import InvalidValueError
from propwatch.flight import Flight, Source, Stream
from propwatch.labels import DamageLabel
from propwatch.progress import Progress
from propwatch.sim import sensors
from propwatch.sim.airframe import Airframe, build_airframe
from propwatch.sim.controller import Controller
from propwatch.sim.damage import check_label, rotor_set
from propwatch.sim.dynamics import Body, quat_from_euler
from propwatch.sim.params import SimParams, sim_vehicle
from propwatch.sim.payload import NO_OFFSET, check_load, loaded_params, offset_moment, trim_thrusts
from propwatch.sim.profile import setpoints
from propwatch.sim.sensors import LOG_HZ, PHYS_HZ, PHYS_PER_LOG
from propwatch.sim_version import SIM_VERSION
from propwatch.vehicle import Vehicle

log = logging.getLogger(__name__)

CTRL_DIV = 3
#: The slowest log rate simulated (the detector needs 5 Hz bands from 1 Hz below Nyquist).
MIN_LOG_HZ = 20.0
CTRL_HZ = PHYS_HZ / CTRL_DIV  # 666 Hz
CMD_DIV = 2
CMD_HZ = CTRL_HZ / CMD_DIV  # 333 Hz
ATT_DIV = 2  # attitude loop at 333 Hz
SLOW_DIV = 6  # vertical loop, translation, gyroscopic and wind torques at 111 Hz
MIN_DURATION_S = 2.0
MAX_DURATION_S = 3600.0
_CHUNK_LOG = 2220  # logged samples per post-processing chunk (10 s)


@dataclass(frozen=True)
class FlightSpec:
    """One flight to simulate: its damage, seed, extra metadata and the seed of the airframe
    that flies it (see :mod:`propwatch.sim.airframe`)."""

    label: DamageLabel
    seed: int
    metadata: dict[str, Any] = field(default_factory=dict)
    airframe: int = 0


def _rngs(seed: int) -> dict[str, np.random.Generator]:
    # new streams go at the end: the first children of a SeedSequence do not depend on how many are spawned
    names = ("damage", "profile", "broadband", "noise", "flap", "wind", "turbulence", "estimate")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {n: np.random.default_rng(c) for n, c in zip(names, children)}


def _trim(
    vehicle: Vehicle, p: SimParams, specs: list[FlightSpec], kt: np.ndarray, kq: np.ndarray, moment: np.ndarray
) -> np.ndarray:
    """Rotor speeds (B, n) that hold the weight and the roll/pitch ``moment`` (2,) N m of a
    centre-of-mass offset (zeros: none) with no yaw moment (least-norm for n > 4).

    Raises InvalidValueError for damage the vehicle could not fly with: a rotor needing more than
    90 % of its full-throttle thrust to hover.
    """
    out = np.empty_like(kt)
    for i in range(kt.shape[0]):
        thrusts = trim_thrusts(vehicle, kt[i], kq[i], p.weight_n, moment)
        limit = kt[i] * p.omega_max**2 * 0.9
        if np.any(thrusts <= 0) or np.any(thrusts > limit):
            r = int(np.argmax(thrusts / limit))
            raise InvalidValueError(
                f"{specs[i].label}: the vehicle could not fly with this damage: rotor {r + 1} would need "
                f"{thrusts[r]:.1f} N to hover and gives at most {limit[r] / 0.9:.1f} N"
            )
        out[i] = np.sqrt(thrusts / kt[i])
    return out


def _check_imbalance(p: SimParams, specs: list[FlightSpec], imbalance: np.ndarray, wr: np.ndarray) -> None:
    """Refuse damage whose rotating imbalance force at hover exceeds the vehicle's weight: the
    frame (and the real vehicle) would not survive it."""
    force = np.abs(imbalance) * wr**2
    for i, spec in enumerate(specs):
        r = int(np.argmax(force[i]))
        if force[i, r] > p.weight_n:
            raise InvalidValueError(
                f"{spec.label}: the vehicle could not fly with this damage: rotor {r + 1}'s imbalance "
                f"would shake it with {force[i, r]:.0f} N at hover, more than its {p.weight_n:.0f} N weight"
            )


class _LowPassNoise:
    """Unit-variance first-order low-pass noise (time constant ``tau``) at ``fs``, (k, 3) a block,
    the filter's state carried from block to block."""

    def __init__(self, rng: np.random.Generator, fs: float, tau: float) -> None:
        self.rng = rng
        a = math.exp(-1.0 / (tau * fs))
        self._b, self._a = [math.sqrt(1 - a * a)], [1.0, -a]
        self._zi = np.zeros((1, 3))

    def next(self, k: int) -> np.ndarray:
        y, self._zi = signal.lfilter(self._b, self._a, self.rng.standard_normal((k, 3)), axis=0, zi=self._zi)
        return y


class _Wind:
    """Outdoor wind in NED, (k, 3) a block: a mean of 1-4 m/s from a random direction plus gusts
    (first-order, tau 2 s, 1 m/s rms horizontally, 0.3 m/s vertically)."""

    def __init__(self, rng: np.random.Generator, fs: float) -> None:
        heading = rng.uniform(0, 2 * np.pi)
        self.mean = rng.uniform(1.0, 4.0) * np.array([np.cos(heading), np.sin(heading), 0.0])
        self._gusts = _LowPassNoise(rng, fs, 2.0)

    def next(self, k: int) -> np.ndarray:
        return self.mean + self._gusts.next(k) * np.array([1.0, 1.0, 0.3])


class _Disturbance:
    """External torque on the body, (k, 3) N m a block: the trim of a centre of mass off the
    rotors' centre (the airframe's offset plus this flight's battery placement,
    ``battery_offset_m`` rms per horizontal axis, plus the load's ``com_offset_m``; weight x offset)
    and of the airframe's tilted motors (about z), plus air turbulence (first-order, tau 0.2 s,
    ``turbulence_torque_n_m`` rms on roll and pitch, an eighth of it on yaw; three times as much
    outdoors with wind)."""

    def __init__(
        self, rng: np.random.Generator, frame: Airframe, fs: float, p: SimParams, wind: bool,
        com_offset_m: tuple[float, float] = NO_OFFSET,
    ) -> None:
        cx, cy = frame.cg_m + rng.normal(0.0, p.battery_offset_m, 2)
        if com_offset_m != NO_OFFSET:
            cx, cy = cx + com_offset_m[0], cy + com_offset_m[1]
        self.trim = np.array([cy * p.weight_n, -cx * p.weight_n, frame.yaw_trim_n_m])
        self.level = p.turbulence_torque_n_m * (3.0 if wind else 1.0) * np.array([1.0, 1.0, 1.0 / 8.0])
        self._turbulence = _LowPassNoise(rng, fs, 0.2)

    def next(self, k: int) -> np.ndarray:
        return self.trim + self._turbulence.next(k) * self.level


def n_log_samples(duration: float) -> int:
    """Logged IMU samples for a flight of ``duration`` seconds (validates the duration)."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration)) or not (
        MIN_DURATION_S <= duration <= MAX_DURATION_S
    ):
        raise InvalidValueError(
            f"duration must be between {MIN_DURATION_S:g} and {MAX_DURATION_S:g} s, got {duration!r}"
        )
    return int(round(duration * LOG_HZ))


def simulate_batch(
    vehicle: str | Vehicle,
    specs: list[FlightSpec],
    duration: float,
    wind: bool = False,
    progress: Progress | None = None,
    log_rate: float | None = None,
    payload_kg: float = 0.0,
    com_offset_m: tuple[float, float] = NO_OFFSET,
) -> list[Flight]:
    """Simulate ``specs`` together (one vectorised loop) and return one Flight each.

    The IMU is logged at ``log_rate`` Hz (None: the vehicle's usual rate, its ``log_hz``; at most
    the internal 1998 Hz) as the mean over each logging interval, as PX4's ``sensor_combined`` is,
    or low-passed and sampled for a vehicle with a low-pass logger: either way vibration above the
    log's Nyquist frequency aliases into it. ``progress`` is called now and then with the fraction
    done (0 to 1). BLAS runs single-threaded here: the matrices are tiny and threads only add
    contention. Every flight carries ``payload_kg`` with the loaded centre of mass at
    ``com_offset_m`` (x forward, y right, m; see :mod:`propwatch.sim.payload` for the model and
    its limits).
    """
    rate = resolve_log_rate(vehicle, log_rate)
    payload, com = check_load(payload_kg, com_offset_m)
    with threadpool_limits(limits=1, user_api="blas"):
        return _simulate_batch(vehicle, specs, duration, wind, progress, rate, payload, com)


def check_log_rate(log_rate: float) -> None:
    if not (isinstance(log_rate, (int, float)) and math.isfinite(log_rate) and MIN_LOG_HZ <= log_rate <= PHYS_HZ):
        raise InvalidValueError(
            f"the simulator logs at {MIN_LOG_HZ:g} to {PHYS_HZ:g} Hz (its internal rate), got {log_rate!r}"
        )


def resolve_log_rate(vehicle: str | Vehicle, log_rate: float | None) -> float:
    """The rate a flight of ``vehicle`` is logged at: ``log_rate``, or the vehicle's usual one
    (``log_hz``) when None; checked (raises InvalidValueError)."""
    rate = sim_vehicle(vehicle)[1].log_hz if log_rate is None else log_rate
    check_log_rate(rate)
    return float(rate)


def _simulate_batch(
    vehicle: str | Vehicle,
    specs: list[FlightSpec],
    duration: float,
    wind: bool,
    progress: Progress | None,
    log_rate: float,
    payload_kg: float,
    com_offset_m: tuple[float, float],
) -> list[Flight]:
    veh, p = sim_vehicle(vehicle)
    sim_name = vehicle if isinstance(vehicle, str) else veh.name
    p = loaded_params(veh, p, payload_kg, com_offset_m, sim_name)
    n_log = n_log_samples(duration)
    if not specs:
        return []
    n = veh.n_rotors
    for s in specs:
        check_label(s.label, veh)
    rngs = [_rngs(s.seed) for s in specs]
    frames = [build_airframe(s.airframe, n, p) for s in specs]
    b = len(specs)
    log.info("simulating %d %s flights of %g s in one batch", b, sim_name, duration)
    k_steps = n_log * PHYS_PER_LOG // CTRL_DIV
    n_phys = n_log * PHYS_PER_LOG
    rotors = rotor_set([s.label for s in specs], frames, n, p, [r["damage"] for r in rngs])
    vib = sensors.vibration_model(veh, p, rotors)
    sp = setpoints([r["profile"] for r in rngs], k_steps, CTRL_HZ)
    # The yaw setpoint integrates the yaw rate (carried from chunk to chunk, as one cumsum would).
    yaw_sp = np.zeros(b)
    # The flap envelope and the broadband vibration (at hover) at the internal rate, generated a
    # chunk at a time: the controller sees their gyro parts at the control steps, the log all of it.
    flaps = None
    if np.any(rotors.flap_imbalance > 0) or np.any(rotors.flap_thrust > 0):
        flaps = [sensors.FlapEnvelope(r["flap"]) for r in rngs]
    bbs = [sensors.Broadband(r["broadband"], n_phys, p) for r in rngs]
    winds = [_Wind(r["wind"], CTRL_HZ) for r in rngs] if wind else None
    disturbances = [_Disturbance(r["turbulence"], f, CTRL_HZ, p, wind, com_offset_m) for r, f in zip(rngs, frames)]
    # the vertical speed the vertical loop sees: the state estimate's white noise, one value per loop step
    vz_noise = None
    if p.vz_noise_m_s > 0:
        n_slow = (k_steps + SLOW_DIV - 1) // SLOW_DIV
        vz_noise = np.stack([r["estimate"].standard_normal(n_slow) for r in rngs], axis=1) * p.vz_noise_m_s

    body = Body(veh, p, rotors.kt, rotors.kq, 1.0 / PHYS_HZ)
    body.set_substeps(CTRL_DIV)
    ctrl = Controller(veh, p, b, CTRL_HZ)
    body.wr = _trim(veh, p, specs, rotors.kt, rotors.kq, offset_moment(p, com_offset_m))
    _check_imbalance(p, specs, rotors.imbalance, body.wr)
    u0 = (body.wr - p.omega_idle) / (p.omega_max - p.omega_idle)
    c0 = u0 @ veh.allocation.T
    ctrl.start(np.zeros((b, 3)), c0[:, :3], c0[:, 3])

    # commands and attitude are logged whole; the states at the controller rate only for the
    # chunk being flown (and the one before it, logged once its successor's first step is known)
    n_cmd = (k_steps + CMD_DIV - 1) // CMD_DIV
    cmd = _Commands(
        np.empty((n_cmd, b, 3), np.float32), np.empty((n_cmd, b), np.float32), np.empty((n_cmd, b, n), np.float32),
        np.empty((n_cmd, b, 4)),
    )
    loggers = [_Logger(p, vib.select(i), rngs[i]["noise"], rotors.kt[i], n_log, log_rate) for i in range(b)]
    step = _CHUNK_LOG * PHYS_PER_LOG // CTRL_DIV  # controller steps per chunk
    rows = min(step, k_steps) + 1
    states = [_States.empty(rows, b, n) for _ in range(2)]

    dt_c = 1.0 / CTRL_HZ
    inv_weight = 1.0 / p.weight_n
    thrust_total = (rotors.kt * body.wr**2).sum(axis=1)
    thrust_slow = np.zeros(b)
    ext: np.ndarray | None = None
    report_every = max(1, k_steps // 100)
    pending: _Chunk | None = None
    for c, k0 in enumerate(range(0, k_steps, step)):
        k1 = min(k_steps, k0 + step)
        m = (k1 - k0) * CTRL_DIV
        rec = states[c % 2]
        bb = [g.next(m) for g in bbs]
        env = None if flaps is None else np.stack([f.next(m) for f in flaps])  # (B, m) complex
        bb_gyro = np.stack([x[::CTRL_DIV, 3:] for x in bb], axis=1)  # (k1 - k0, B, 3)
        env_ctrl = None if env is None else env[:, ::CTRL_DIV].T.copy()  # (k1 - k0, B)
        rate = sp.yaw_rate[:, k0:k1]
        yaw = np.cumsum(np.concatenate([yaw_sp[:, None], rate], axis=1), axis=1)[:, 1:]
        yaw_sp = yaw[:, -1]
        q_sp = quat_from_euler(sp.roll[:, k0:k1].T, sp.pitch[:, k0:k1].T, yaw.T / CTRL_HZ).copy()  # (k1 - k0, B, 4)
        yaw_rate = rate.T.copy()
        vz_sp = sp.vz[:, k0:k1].T.copy()
        torque_ext = np.stack([d.next(k1 - k0) for d in disturbances], axis=1)  # (k1 - k0, B, 3)
        wind_v = None if winds is None else np.stack([w.next(k1 - k0) for w in winds], axis=1)
        if ext is None:
            ext = body.gyroscopic() + torque_ext[0]
        for k in range(k0, k1):
            j = k - k0
            # The controller's gyro: rigid-body rate + frame vibration + broadband vibration.
            gyro = vib.gyro_1rev(body.wr, body.psi, None if env_ctrl is None else env_ctrl[j])
            gyro += body.w
            gyro += bb_gyro[j] * (thrust_total * inv_weight)[:, None]
            if k % ATT_DIV == 0:
                ctrl.attitude(body.q, q_sp[j], yaw_rate[j])
            if k % SLOW_DIV == 0:
                q = body.q
                vz = body.v[:, 2] if vz_noise is None else body.v[:, 2] + vz_noise[k // SLOW_DIV]
                ctrl.vertical(1.0 - 2.0 * (q[:, 1] * q[:, 1] + q[:, 2] * q[:, 2]), vz, vz_sp[j], SLOW_DIV * dt_c)
            torque, u = ctrl.rate(gyro)
            rec.w[j] = body.w
            rec.wr[j] = body.wr
            rec.psi[j] = body.psi
            if k % CMD_DIV == 0:
                i = k // CMD_DIV
                cmd.torque[i] = torque
                cmd.thrust[i] = ctrl.thrust
                cmd.u[i] = u
                cmd.q[i] = body.q
            w_mean, thrust_total = body.control_step(ctrl.rotor_command(u), ext, CTRL_DIV)
            body.rotate(w_mean, dt_c)
            rec.sf[j] = body.specific_force(thrust_total)
            thrust_slow += thrust_total
            if k % SLOW_DIV == SLOW_DIV - 1:
                # velocity, drag, and the gyroscopic and disturbance torques at the slow rate
                body.translate(thrust_slow * (1.0 / SLOW_DIV), None if wind_v is None else wind_v[j], SLOW_DIV * dt_c)
                thrust_slow[:] = 0.0
                ext = body.gyroscopic() + torque_ext[j]
            if j == 0 and pending is not None:
                # the chunk before is logged with this first step as its interpolation's end
                _log_chunk(loggers, pending, rec.first())
                pending = None
            if progress is not None and k % report_every == 0:
                progress("simulate", 0.98 * k / k_steps)
        pending = _Chunk(rec, k1 - k0, bb, env)
    if pending is not None:
        _log_chunk(loggers, pending, None)
    del sp, pending, states, rec, vz_noise  # before the flights' float64 copies
    flights = [
        lg.flight(veh, sim_name, spec, i, cmd, duration, wind, payload_kg, com_offset_m)
        for i, (lg, spec) in enumerate(zip(loggers, specs))
    ]
    if progress is not None:
        progress("simulate", 1.0)
    return flights


@dataclass(frozen=True)
class _States:
    """States at the controller rate over one chunk, (rows, B, ...)."""

    sf: np.ndarray  # specific force, body
    w: np.ndarray  # body rates
    wr: np.ndarray  # rotor speeds
    psi: np.ndarray  # rotor angles

    @classmethod
    def empty(cls, rows: int, b: int, n: int) -> _States:
        return cls(np.empty((rows, b, 3), np.float32), np.empty((rows, b, 3), np.float32),
                   np.empty((rows, b, n), np.float32), np.empty((rows, b, n)))

    def first(self) -> _States:
        """Row 0 alone (a copy: the buffer is reused)."""
        return _States(self.sf[:1].copy(), self.w[:1].copy(), self.wr[:1].copy(), self.psi[:1].copy())


@dataclass(frozen=True)
class _Chunk:
    """A flown chunk waiting to be logged: its ``steps`` states and its internal-rate inputs."""

    states: _States
    steps: int
    bb: list[np.ndarray]  # broadband per flight, (steps * CTRL_DIV, 6) float32
    env: np.ndarray | None  # flap envelope, (B, steps * CTRL_DIV) complex


@dataclass(frozen=True)
class _Commands:
    """Commands and attitude at CMD_HZ over the whole flight."""

    torque: np.ndarray  # (C, B, 3)
    thrust: np.ndarray  # (C, B)
    u: np.ndarray  # (C, B, n)
    q: np.ndarray  # (C, B, 4)


def _log_chunk(loggers: list[_Logger], chunk: _Chunk, after: _States | None) -> None:
    """Log ``chunk`` for every flight; ``after`` is the step after it (None at the flight's end)."""
    s, k = chunk.states, chunk.steps
    for i, lg in enumerate(loggers):
        x = [a[:k, i] for a in (s.sf, s.w, s.wr, s.psi)]
        if after is not None:
            x = [np.concatenate([a, nxt[:, i]]) for a, nxt in zip(x, (after.sf, after.w, after.wr, after.psi))]
        lg.feed(*x, k, chunk.bb[i], None if chunk.env is None else chunk.env[i])


def _to_phys(x: np.ndarray) -> np.ndarray:
    """Controller-rate samples (K, d) -> internal rate (K * CTRL_DIV, d), linear in between."""
    nxt = np.concatenate([x[1:], x[-1:]])
    frac = np.arange(CTRL_DIV) / CTRL_DIV
    out = x[:, None, :] + (nxt - x)[:, None, :] * frac[None, :, None]
    return out.reshape(-1, x.shape[1])


class _Logger:
    """One flight's IMU log, chunk after chunk: brings the states to the internal rate, adds
    vibration, broadband (at hover) and sensor noise, and logs them as PX4 does (at 222 Hz, means
    of 9 internal samples; at another ``log_rate``, means over its logging intervals) or, for a
    low-pass logger, as the Crazyflie does (filtered, newest sample)."""

    def __init__(
        self, p: SimParams, vib: sensors.VibrationModel, noise: np.random.Generator, kt: np.ndarray, n_log: int, log_rate: float
    ) -> None:
        self.p, self.vib, self.noise, self.kt = p, vib, noise, kt
        self.log_rate = log_rate
        n_phys = n_log * PHYS_PER_LOG
        self.acc = np.empty((n_log, 3))
        self.gyro = np.empty((n_log, 3))
        self.sampled = p.imu_lpf_acc_hz > 0 or p.imu_lpf_gyro_hz > 0
        self.other: sensors.IntervalMeans | sensors.LowPassSampler | None
        if self.sampled:
            self.other = sensors.LowPassSampler(log_rate, n_phys, [p.imu_lpf_acc_hz] * 3 + [p.imu_lpf_gyro_hz] * 3)
        else:
            self.other = None if log_rate == LOG_HZ else sensors.IntervalMeans(log_rate, n_phys, 6)
        self._j = 0  # internal samples logged

    def feed(
        self, sf: np.ndarray, w: np.ndarray, wr: np.ndarray, psi: np.ndarray, steps: int, bb: np.ndarray, env: np.ndarray | None
    ) -> None:
        """Log ``steps`` controller steps (the state arrays may hold one more step, the end of the
        last step's interpolation), with their broadband ``bb`` and flap envelope ``env``."""
        p = self.p
        m = steps * CTRL_DIV
        j0 = self._j
        self._j += m
        wr = _to_phys(wr.astype(np.float64))[:m]
        psi = _to_phys(psi)[:m]
        scale = ((self.kt * wr * wr).sum(axis=1) / p.weight_n)[:, None]
        noise = sensors.sensor_noise(self.noise, m, p)
        vib_acc, vib_gyro = self.vib.outputs(wr, psi, env)
        a = _to_phys(sf.astype(np.float64))[:m] + vib_acc
        a += bb[:, :3] * scale + noise[:, :3]
        g = _to_phys(w.astype(np.float64))[:m] + vib_gyro
        g += bb[:, 3:] * scale + noise[:, 3:]
        if self.other is not None:
            self.other.feed(np.column_stack([a, g]))
            return
        l0 = j0 // PHYS_PER_LOG
        self.acc[l0 : l0 + m // PHYS_PER_LOG] = sensors.px4_average(a)
        self.gyro[l0 : l0 + m // PHYS_PER_LOG] = sensors.px4_average(g)

    def flight(
        self,
        veh: Vehicle,
        sim_name: str,
        spec: FlightSpec,
        i: int,
        rec: _Commands,
        duration: float,
        wind: bool,
        payload_kg: float,
        com_offset_m: tuple[float, float],
    ) -> Flight:
        """Flight ``i`` of the batch, once every chunk is logged."""
        log_rate, sampled = self.log_rate, self.sampled
        acc, gyro = self.acc, self.gyro
        if self.other is not None:
            imu = self.other.samples() if isinstance(self.other, sensors.LowPassSampler) else self.other.means()
            acc, gyro = imu[:, :3], imu[:, 3:]
            t_log = (np.arange(imu.shape[0]) + 1) / log_rate  # each interval's end (its edges are on the internal grid)
        else:
            t_log = (np.arange(acc.shape[0]) + 1) / LOG_HZ
        n_cmd = rec.thrust.shape[0]
        t_cmd = np.arange(n_cmd) * (CMD_DIV / CTRL_HZ)
        cmd: slice | np.ndarray = slice(None)
        if sampled:
            # one record per logging instant: the newest commands and attitude with the IMU sample
            cmd = np.minimum(np.floor(t_log * (CTRL_HZ / CMD_DIV) + 1e-9).astype(np.int64), n_cmd - 1)
            t_cmd = t_log
        meta = {
            "simulator": {
                "version": SIM_VERSION,
                "vehicle": sim_name,
                "seed": int(spec.seed),
                "airframe": int(spec.airframe),
                "duration_s": float(duration),
                "wind": bool(wind),
                "payload_kg": payload_kg,
                "com_offset_m": list(com_offset_m),
                "internal_hz": PHYS_HZ,
                "controller_hz": CTRL_HZ,
                "log_hz": log_rate,
                "logger": "low-pass, newest sample" if sampled else "interval means",
                "command_hz": log_rate if sampled else CMD_HZ,
                "phases_s": [0.0, duration / 3, 2 * duration / 3, float(duration)],
            },
            **spec.metadata,
        }
        return Flight(
            acc=Stream(t_log, acc),
            gyro=Stream(t_log, gyro),
            torque=Stream(t_cmd, rec.torque[cmd, i].astype(np.float64)),
            thrust=Stream(t_cmd, rec.thrust[cmd, i].astype(np.float64)),
            motors=Stream(t_cmd, rec.u[cmd, i].astype(np.float64)),
            attitude=Stream(t_cmd, rec.q[cmd, i]),
            vehicle=veh,
            label=spec.label,
            source=Source(path="", format="sim", converter="propwatch.sim"),
            metadata=meta,
        )
