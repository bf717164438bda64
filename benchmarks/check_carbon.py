"""The simulated carbon quad against its real logs: 1/rev line, per-axis band power, the cut's growth.

Real: the two carbon-quad CSVs of the shared data (healthy, and asymmetric damage of severity
code "164" on rotor 1; both with the 1 kg payload), acc and gyro at about 222 Hz. Simulated:
``carbon-quad`` with the same payload, healthy and with :data:`DAMAGED` (same airframe, one
batch), logged at the real logs' rate. The real severity code has no published unit, so the
simulated cut is the asymmetric rotor-1 cut whose thrust loss speeds the damaged rotor up in
hover as much as the real cut does (the ratio of the damaged flight's 1/rev line to the healthy
flight's).

Printed, real against simulated with their ratio:

- the hover 1/rev line of each flight (:func:`propwatch.models.transfer.rotor_frequency` over
  the first third of the flight, the paper's hover phase);
- per IMU axis, the power (Welch PSD integrated over the band, unit^2) of each flight in four
  bands: :data:`LOW_HZ`, the floor :data:`FLOOR_HZ` and, placed on the pair's healthy hover line
  ``f1``, the 1/rev band
  :data:`ONE_REV` times ``f1`` (wide enough for the damaged rotor's faster line) and the 2/rev
  band :data:`TWO_REV` times ``f1`` folded about the log's Nyquist frequency (where it lies in a
  222 Hz log);
- the cut's growth: per axis, the damaged flight's 1/rev band power over the healthy flight's.

Calibrated on these (in :mod:`propwatch.sim.params`, ``CARBON_QUAD``; the payload and the log
rate are the real flights'): ``kt`` from the healthy hover line at the real all-up mass; the
cut in :data:`DAMAGED` from the damaged/healthy line ratio; ``frame_acc_gain_xy``,
``frame_acc_z_coupling``, ``frame_gyro_gain_xy`` and ``frame_gyro_gain_z`` from the damaged
flight's 1/rev band power per axis (where the cut's line dominates); ``frame_mode_hz`` and
``frame_acc_gain_z`` from the healthy flight's 2/rev band in acc z (the vertical blade-passing
force) against the 1/rev band; ``residual_imbalance_kg_m`` from the healthy flight's 1/rev band
power, which with the frame fixed sets the growth; the ``broadband_*`` levels from the floor
band :data:`FLOOR_HZ` between the band below 20 Hz and the 1/rev line. ``blade_tip_density_kg_m``
is an estimate for a carbon blade's tip, not a fit: the cut's imbalance and the frame gains enter
the levels only as a product, and the estimate keeps the imbalance force below the weight.

Not matched, for want of physics:

- the simulated frame responds alike in x and y (one ``frame_*_gain_xy``) and a rotating
  imbalance shakes both alike, so the real flights' unequal x and y levels, whose larger axis is
  not the same in the healthy and the damaged flight, are matched in their mean only (and so is
  the growth per axis);
- the 2/rev is a vertical blade-passing force only: the real logs' in-plane and yaw 2/rev (acc
  x/y, gyro z in the 2/rev band) has no source in the simulator;
- the vibration has no harmonics above 2/rev, and the frame responds linearly: in the real
  damaged flight the band below 20 Hz and the floor rise with the cut (a 3/rev near the log
  rate folds to a few Hz), the simulated ones do not;
- the real flights' pilot is the simulator's paper profile (the band below 20 Hz of acc is
  mostly manoeuvring); ``turbulence_torque_n_m`` is left as it was.
Usage: .venv/bin/python benchmarks/check_carbon.py [--duration 120] [--seed 1] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import welch

from propwatch.converters import read_log
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.models.transfer import rotor_frequency
from propwatch.sim import SIM_VEHICLES, FlightSpec, simulate_batch
from propwatch.vehicle import Vehicle

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import Report

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
HEALTHY_CSV = DATA / "csv" / "carbonquad_M1_Hnominal_1000g_inertial.csv"
DAMAGED_CSV = DATA / "csv" / "carbonquad_M1_Hasymm164_1000g_inertial.csv"
REAL_DAMAGED_LABEL = "asymmetric:severity=164code@1"
PAYLOAD_KG = 1.0
#: The simulated stand-in for the real cut (see the module docstring).
DAMAGED = "asymmetric:0:45@1"
AXES = ("acc x", "acc y", "acc z", "gyro x", "gyro y", "gyro z")
LOW_HZ = (1.0, 20.0)
FLOOR_HZ = (25.0, 45.0)
ONE_REV = (0.9, 1.25)
TWO_REV = (1.95, 2.1)
NPERSEG = 1024


@dataclass(frozen=True)
class Pair:
    """What is compared of one healthy and one damaged flight."""

    rate_hz: float  # the healthy flight's IMU rate
    hover_hz: float  # healthy hover 1/rev line
    damaged_hz: float  # damaged flight's hover 1/rev line
    bands: dict[str, np.ndarray]  # "healthy low" ... "damaged 2/rev" -> (6,) power per axis
    band_hz: dict[str, tuple[float, float]]

    @property
    def growth(self) -> np.ndarray:
        return self.bands["damaged 1/rev"] / self.bands["healthy 1/rev"]


def loaded(vehicle: Vehicle, payload_kg: float = PAYLOAD_KG) -> Vehicle:
    """``vehicle`` with the payload in its mass: the search range of its 1/rev line."""
    params = dict(vehicle.params, mass_kg=float(vehicle.params["mass_kg"]) + payload_kg)
    return Vehicle(vehicle.name, vehicle.rotor_xy, vehicle.spin, params)


def imu(flight: Flight) -> tuple[np.ndarray, float]:
    """(N, 6) acc and gyro on the acc grid, and the rate."""
    t = flight.acc.t
    g = np.column_stack([np.interp(t, flight.gyro.t, flight.gyro.values[:, k]) for k in range(3)])
    return np.column_stack([flight.acc.values, g]), float(flight.acc.nominal_rate_hz)


def hover_line(flight: Flight, vehicle: Vehicle) -> float:
    """The 1/rev line (Hz) of the flight's first third (its hover phase)."""
    t0, t1 = flight.acc.t[0], flight.acc.t[-1]
    hz = rotor_frequency([flight.slice(t0, t0 + (t1 - t0) / 3)], vehicle).hz
    if hz is None:
        raise RuntimeError("no 1/rev line found")
    return hz


def fold(f: float, fs: float) -> float:
    """Where a line at ``f`` Hz lies in a log at ``fs`` Hz."""
    f = f % fs
    return fs - f if f > fs / 2 else f


def band_power(x: np.ndarray, fs: float, lo: float, hi: float) -> np.ndarray:
    f, p = welch(x - x.mean(axis=0), fs=fs, nperseg=NPERSEG, axis=0)
    sel = (f >= lo) & (f < hi)
    return p[sel].sum(axis=0) * (f[1] - f[0])


def compare(healthy: Flight, damaged: Flight, vehicle: Vehicle) -> Pair:
    f1 = hover_line(healthy, vehicle)
    fd = hover_line(damaged, vehicle)
    fs = float(healthy.acc.nominal_rate_hz)
    two = sorted(fold(k * f1, fs) for k in TWO_REV)
    band_hz = {"low": LOW_HZ, "floor": FLOOR_HZ, "1/rev": (ONE_REV[0] * f1, ONE_REV[1] * f1), "2/rev": (two[0], two[1])}
    bands = {}
    for name, flight in (("healthy", healthy), ("damaged", damaged)):
        x, rate = imu(flight)
        for band, (lo, hi) in band_hz.items():
            bands[f"{name} {band}"] = band_power(x, rate, lo, hi)
    return Pair(fs, f1, fd, bands, band_hz)


def real_pair() -> Pair:
    healthy = read_log(HEALTHY_CSV, label="none")
    damaged = read_log(DAMAGED_CSV, label=REAL_DAMAGED_LABEL)
    return compare(healthy, damaged, loaded(SIM_VEHICLES["carbon-quad"]))


def sim_pair(vehicle: Vehicle, duration: float, seed: int, log_rate: float, damaged: str = DAMAGED) -> Pair:
    specs = [FlightSpec(DamageLabel.none(), seed, {}, 0), FlightSpec(DamageLabel.parse(damaged), seed + 1, {}, 0)]
    h, d = simulate_batch(vehicle, specs, duration, log_rate=log_rate, payload_kg=PAYLOAD_KG)
    return compare(h, d, loaded(vehicle))


def lines(real: Pair, sim: Pair) -> list[str]:
    def row(name: str, r: float, s: float, unit: str = "") -> str:
        return f"{name:34s} {r:12.4g} {s:12.4g} {r / s if s else float('nan'):10.3g}{unit}"

    out = [f"{'':34s} {'real':>12s} {'sim':>12s} {'real/sim':>10s}"]
    out.append(row("healthy hover 1/rev (Hz)", real.hover_hz, sim.hover_hz))
    out.append(row("damaged hover 1/rev (Hz)", real.damaged_hz, sim.damaged_hz))
    out.append(row("damaged / healthy line", real.damaged_hz / real.hover_hz, sim.damaged_hz / sim.hover_hz))
    for band in real.band_hz:
        r_lo, r_hi = real.band_hz[band]
        s_lo, s_hi = sim.band_hz[band]
        out.append(f"band {band}: real {r_lo:.1f}-{r_hi:.1f} Hz, sim {s_lo:.1f}-{s_hi:.1f} Hz; power, (m/s^2)^2 or (rad/s)^2")
        for flight in ("healthy", "damaged"):
            key = f"{flight} {band}"
            for k, axis in enumerate(AXES):
                out.append(row(f"  {flight} {axis}", real.bands[key][k], sim.bands[key][k]))
    out.append("the cut's growth: damaged / healthy 1/rev band power")
    for k, axis in enumerate(AXES):
        out.append(row(f"  {axis}", real.growth[k], sim.growth[k]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="seconds per simulated flight")
    ap.add_argument("--seed", type=int, default=1, help="seed of the simulated healthy flight (the damaged one: +1)")
    ap.add_argument("--write", type=Path, help="write the table as a section of docs/results.md")
    args = ap.parse_args()
    t0 = time.perf_counter()
    report = Report()
    real = real_pair()
    rate = real.rate_hz
    sim = sim_pair(SIM_VEHICLES["carbon-quad"], args.duration, args.seed, rate)
    report.line(f"real: {HEALTHY_CSV.name} and {DAMAGED_CSV.name} ({REAL_DAMAGED_LABEL}); sim: carbon-quad with "
                f"{PAYLOAD_KG:g} kg payload, none and {DAMAGED}, {args.duration:g} s, seeds {args.seed} and "
                f"{args.seed + 1}, airframe 0, logged at {rate:.2f} Hz; Welch {NPERSEG} samples")
    for text in lines(real, sim):
        report.line(text)
    report.line(f"{time.perf_counter() - t0:.0f} s")
    report.write(args.write, "check_carbon", "Simulated carbon quad against its real logs (check_carbon.py)")


if __name__ == "__main__":
    main()
