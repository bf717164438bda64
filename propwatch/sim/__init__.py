"""Physical simulator of multirotor flights with a damaged propeller.

``simulate(vehicle="f450", label=None, duration=120.0, seed=0, wind=False, airframe=0)`` flies
one flight; ``campaign(name="paper", rotors="1", ...)`` flies the paper's 18 propellers together
in one vectorised batch. Flights come as the vehicle's autopilot logs them: for the PX4 vehicles
(``f450``, ``carbon-quad``, ``hexa``) ``sensor_combined`` acc/gyro at 222 Hz (mean of 9 samples
at 1998 Hz), torque/thrust commands, motor outputs and attitude at 333 Hz; for ``crazyflie`` the
firmware's low-passed IMU and the commands in one record at 100 Hz, on the converter's scales.
``airframe`` seeds the vehicle's build trims (:mod:`propwatch.sim.airframe`), ``seed`` the rest;
``payload_kg`` and ``com_offset_m`` load the vehicle (:mod:`propwatch.sim.payload`).
"""

from __future__ import annotations

from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.progress import Progress
from propwatch.sim.campaign import PAPER_PROPELLERS, campaign, flight_file_name, paper_label
from propwatch.sim.params import SIM_VEHICLES, SimParams, sim_vehicle
from propwatch.sim.simulator import FlightSpec, simulate_batch
from propwatch.sim_version import SIM_VERSION
from propwatch.vehicle import Vehicle


def simulate(
    vehicle: str | Vehicle = "f450",
    label: DamageLabel | str | None = None,
    duration: float = 120.0,
    seed: int = 0,
    wind: bool = False,
    progress: Progress | None = None,
    airframe: int = 0,
    log_rate: float | None = None,
    payload_kg: float = 0.0,
    com_offset_m: tuple[float, float] = (0.0, 0.0),
) -> Flight:
    """One simulated flight; ``label`` a DamageLabel or its text (``asymmetric:0:15@1``), None for
    healthy; the IMU logged at ``log_rate`` Hz (None: the vehicle's usual rate); carrying
    ``payload_kg`` with the loaded centre of mass ``com_offset_m`` (x forward, y right, m) off the
    rotors' centre."""
    if label is None:
        label = DamageLabel.none()
    elif isinstance(label, str):
        label = DamageLabel.parse(label)
    spec = FlightSpec(label, int(seed), {}, int(airframe))
    return simulate_batch(vehicle, [spec], duration, wind, progress, log_rate, payload_kg, com_offset_m)[0]


__all__ = [
    "PAPER_PROPELLERS",
    "SIM_VEHICLES",
    "SIM_VERSION",
    "FlightSpec",
    "SimParams",
    "campaign",
    "flight_file_name",
    "paper_label",
    "sim_vehicle",
    "simulate",
    "simulate_batch",
]
