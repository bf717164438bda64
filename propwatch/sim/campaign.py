"""The paper's test campaign: 18 propellers, each flown on rotor 1 (or on every rotor).

The table is the paper's Fig. 2 / ``paper_propellers.csv`` of its companion repository
(propeller number, damage type, cut of each tip in mm); it is written out here so the simulator
needs no data files. The paper's campaign has one healthy flight; a model trained on one
healthy flight takes that flight's quirks (its pilot, turbulence, battery placement) for the
healthy vehicle and calls other healthy flights damaged, so a campaign also flies
``extra_healthy`` healthy flights of other seeds (0: the paper's campaign exactly).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from concurrent.futures import as_completed

from propwatch.errors import InvalidValueError
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.pool import process_pool
from propwatch.progress import Progress, notify
from propwatch.sim.params import sim_vehicle
from propwatch.sim.payload import loaded_params
from propwatch.sim.sensors import LOG_HZ
from propwatch.sim.simulator import FlightSpec, n_log_samples, resolve_log_rate, simulate_batch
from propwatch.vehicle import Vehicle

#: (propeller number, damage type, cut1 mm, cut2 mm) of the paper's 18 propellers.
PAPER_PROPELLERS: tuple[tuple[int, str, float, float], ...] = (
    (0, "none", 0, 0),
    (1, "symmetric", 5, 5),
    (2, "symmetric", 10, 10),
    (3, "symmetric", 15, 15),
    (4, "symmetric", 20, 20),
    (5, "symmetric", 25, 25),
    (6, "symmetric", 30, 30),
    (7, "symmetric", 35, 35),
    (8, "symmetric", 40, 40),
    (11, "asymmetric", 0, 5),
    (12, "asymmetric", 0, 10),
    (13, "asymmetric", 0, 15),
    (14, "asymmetric", 10, 15),
    (15, "asymmetric", 10, 20),
    (16, "longitudinal", 10, 10),
    (17, "longitudinal", 20, 20),
    (18, "longitudinal", 30, 30),
    (19, "longitudinal", 40, 40),
)
CAMPAIGNS = ("paper",)
#: Healthy flights a campaign adds to the paper's one unless told otherwise.
EXTRA_HEALTHY = 12
#: Most flights simulated in one vectorised batch (bounds memory: about 8 MB per flight-minute).
MAX_BATCH = 24
#: Fewest batches a campaign is split into, so that two cores share the work.
PARALLEL_BATCHES = 2


def paper_label(propeller: int, rotor: int) -> DamageLabel:
    """The label of one of the paper's propellers mounted on ``rotor``."""
    for number, kind, c1, c2 in PAPER_PROPELLERS:
        if number == propeller:
            return DamageLabel.none() if kind == "none" else DamageLabel(kind, (c1, c2), rotor)
    raise InvalidValueError(f"no propeller {propeller} in the paper's campaign")


def campaign_specs(
    name: str, rotors: str, n_rotors: int, seed: int, airframe: int = 0, extra_healthy: int = EXTRA_HEALTHY
) -> list[FlightSpec]:
    """One FlightSpec per flight of campaign ``name`` with the damage on rotor 1 or on every rotor,
    then ``extra_healthy`` healthy flights (seeds 900000 + 1000 * seed + i, metadata
    ``extra_healthy`` i); every flight on the airframe of seed ``airframe`` (as the paper flew
    one F450)."""
    if name not in CAMPAIGNS:
        raise InvalidValueError(f"unknown campaign {name!r}: use one of {', '.join(CAMPAIGNS)}")
    if rotors not in ("1", "all"):
        raise InvalidValueError(f"rotors must be '1' or 'all', got {rotors!r}")
    if not 0 <= extra_healthy <= 999:
        raise InvalidValueError(f"extra healthy flights must be 0 to 999, got {extra_healthy}")
    on = [1] if rotors == "1" else list(range(1, n_rotors + 1))
    specs = []
    for rotor in on:
        for number, kind, _, _ in PAPER_PROPELLERS:
            if kind == "none" and rotor != on[0]:
                continue  # one healthy flight per campaign
            index = len(specs)
            label = paper_label(number, rotor)
            meta = {"campaign": name, "propeller": number}
            specs.append(FlightSpec(label, seed * 100_003 + index, meta, int(airframe)))
    extra = [
        FlightSpec(DamageLabel.none(), 900_000 + 1_000 * seed + i, {"campaign": name, "extra_healthy": i}, int(airframe))
        for i in range(extra_healthy)
    ]
    return specs + extra


def partition(specs: list[FlightSpec]) -> list[list[FlightSpec]]:
    """Split a campaign into batches: at least ``PARALLEL_BATCHES`` (one per core of a 2-core
    machine), at most ``MAX_BATCH`` flights each. The split depends only on the number of flights,
    so a campaign's flights are the same bit for bit whatever the number of workers."""
    if not specs:
        return []
    count = max(min(PARALLEL_BATCHES, len(specs)), math.ceil(len(specs) / MAX_BATCH))
    size = math.ceil(len(specs) / count)
    return [specs[i : i + size] for i in range(0, len(specs), size)]


def campaign(
    name: str = "paper",
    rotors: str = "1",
    vehicle: str | Vehicle = "f450",
    duration: float = 120.0,
    seed: int = 0,
    wind: bool = False,
    progress: Progress | None = None,
    workers: int | None = None,
    airframe: int = 0,
    extra_healthy: int = EXTRA_HEALTHY,
    log_rate: float | None = None,
    payload_kg: float = 0.0,
    com_offset_m: tuple[float, float] = (0.0, 0.0),
) -> list[Flight]:
    """Simulate a whole campaign, batched; flights in table order (rotor by rotor for ``all``),
    then the ``extra_healthy`` healthy flights.

    All flights fly the airframe of seed ``airframe`` (its build trims, see
    :mod:`propwatch.sim.airframe`); ``seed`` varies the flights themselves. Campaigns of two seeds
    on one airframe are the paper's situation; another airframe tests a model on a new vehicle.

    Batches run in ``workers`` processes (default: one per CPU, at most the number of batches);
    the first batch runs in this process and reports ``progress`` (0 to 1). The IMU is logged at
    ``log_rate`` Hz, None for the vehicle's usual rate. Every flight carries ``payload_kg`` with the
    loaded centre of mass at ``com_offset_m`` (:mod:`propwatch.sim.payload`).
    """
    veh, p = sim_vehicle(vehicle)
    # validate before starting workers
    n_log_samples(duration)
    loaded_params(veh, p, payload_kg, com_offset_m, vehicle if isinstance(vehicle, str) else veh.name)
    load = (payload_kg, com_offset_m)
    log_rate = resolve_log_rate(veh, log_rate)
    specs = campaign_specs(name, str(rotors), veh.n_rotors, seed, airframe, extra_healthy)
    batches = partition(specs)
    if workers is None:
        workers = os.cpu_count() or 1
    # fork: workers inherit the imported modules (no re-import of the caller's __main__, which
    # spawn would need guarded); where there is no fork, batches run here one after the other.
    # A daemonic process (a pool worker) may not start children: simulate here too.
    if "fork" not in multiprocessing.get_all_start_methods() or multiprocessing.current_process().daemon:
        workers = 1
    workers = max(1, min(int(workers), len(batches)))

    def batch_done(done: int, fraction: float) -> None:
        notify(progress, "simulate", done + fraction, len(batches))

    results: list[list[Flight] | None] = [None] * len(batches)
    if workers == 1:
        for i, batch in enumerate(batches):
            results[i] = simulate_batch(veh, batch, duration, wind, lambda _s, f, i=i: batch_done(i, f), log_rate, *load)
    else:
        ctx = multiprocessing.get_context("fork")
        with process_pool(workers - 1, mp_context=ctx) as pool:
            futures = {
                pool.submit(simulate_batch, veh, b, duration, wind, None, log_rate, *load): i
                for i, b in enumerate(batches)
                if i > 0
            }
            results[0] = simulate_batch(veh, batches[0], duration, wind, lambda _s, f: batch_done(0, f), log_rate, *load)
            done = 1
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                done += 1
                batch_done(done, 0.0)
    return [f for r in results if r is not None for f in r]


def flight_file_name(flight: Flight, vehicle: str, seed: int, airframe: int = 0) -> str:
    """The file name ``propwatch simulate`` gives a simulated flight: ``f450_asymmetric_0_15_r1_s1``,
    a campaign's ``f450_paper_p13_asymmetric_0_15_r1_s0`` and ``f450_paper_h03_none_s0`` (its
    extra healthy flights), with ``_aN`` for airframe N and ``_100hz`` for another log rate than
    the vehicle's usual one (222 Hz unless its parameters give ``log_hz``), then ``.mcap``."""
    label = str(flight.label or DamageLabel.none()).replace("@", "_r").replace(":", "_").replace(".", "p")
    meta = flight.metadata
    if "propeller" in meta:
        label = f"{meta['campaign']}_p{int(meta['propeller']):02d}_{label}"
    elif "extra_healthy" in meta:
        label = f"{meta['campaign']}_h{int(meta['extra_healthy']):02d}_{label}"
    usual = float(flight.vehicle.params.get("log_hz", LOG_HZ))
    rate = float(meta.get("simulator", {}).get("log_hz", usual))
    return f"{vehicle}_{label}_s{seed}{f'_a{airframe}' if airframe else ''}{f'_{rate:g}hz' if rate != usual else ''}.mcap"
