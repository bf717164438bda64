"""What a flight carries: a payload's mass and where the loaded vehicle's centre of mass sits.

Not every change to a vehicle is a damaged propeller: a heavier vehicle turns its rotors faster
(thrust k_T w^2 holds the weight, so w grows with the square root of the mass), and a centre of
mass off the rotors' centre (body FRD: x forward, y right, metres) makes the weight a steady
moment, (roll, pitch) = (y W, -x W), that the controller trims (a +x offset needs a nose-up, i.e.
positive, pitch command; a +y offset a negative roll command).

The model: the payload is a point mass at the loaded vehicle's centre of mass (a compact load
under the centre plate), so it adds mass and weight but no inertia about the centre of mass;
``com_offset_m`` is that centre's offset, on top of the airframe's build trims and the battery
placement (:mod:`propwatch.sim.airframe`). Not modelled: the inertia the offset itself adds
(the parallel-axis term, about 5 % of the F450's roll inertia at 2 cm), the lower centre of
mass of a slung load (the rotors' height above it), and the IMU's lever arm to the moved centre.

Limits, checked before a flight starts (:func:`loaded_params` raises InvalidValueError): the
payload finite and >= 0; every healthy rotor's hover thrust at most :data:`THRUST_MARGIN` of its
full-throttle thrust (room left to manoeuvre); the trim commands within the rate integrator's
limit (``rate_int_lim``, PX4's ``MC_*RATE_INT_LIM``): beyond it the controller holds the
moment only with a standing attitude error, which is not a trim.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.sim.params import SimParams
from propwatch.vehicle import Vehicle

#: The most of its full-throttle thrust a healthy rotor may need to hover with a payload.
THRUST_MARGIN = 0.8

NO_OFFSET = (0.0, 0.0)


def parse_com_offset(text: str) -> tuple[float, float]:
    """``"X,Y"`` (metres, body frame: x forward, y right) -> (x, y); raises InvalidValueError."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = (float(s) for s in parts)
    except ValueError:
        raise InvalidValueError(
            f"--com-offset must be X,Y in metres (body frame: x forward, y right), e.g. 0.02,0; got {text!r}"
        ) from None
    return x, y


def check_load(payload_kg: float, com_offset_m: tuple[float, float]) -> tuple[float, tuple[float, float]]:
    """``(payload_kg, (x, y))`` as floats, checked: a finite payload >= 0 kg and two finite
    coordinates; raises InvalidValueError."""
    try:
        payload = float(payload_kg)
    except (TypeError, ValueError):
        payload = math.nan
    if not math.isfinite(payload) or payload < 0:
        raise InvalidValueError(f"payload must be a finite mass >= 0 kg, got {payload_kg!r}")
    try:
        x, y = (float(c) for c in com_offset_m)
    except (TypeError, ValueError):
        x = y = math.nan
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidValueError(f"centre-of-mass offset must be two finite numbers x, y in metres, got {com_offset_m!r}")
    return payload, (x, y)


def trim_thrusts(vehicle: Vehicle, kt: np.ndarray, kq: np.ndarray, weight_n: float, moment: np.ndarray) -> np.ndarray:
    """Rotor thrusts (n,) N that hold ``weight_n`` and the roll/pitch rotor ``moment`` (2,) N m
    with no yaw moment (least-norm for n > 4), for rotors of coefficients ``kt``, ``kq`` (n,)."""
    xy = vehicle.rotor_xy
    a = np.vstack([np.ones(len(xy)), -xy[:, 1], xy[:, 0], -vehicle.spin * kq / kt])
    return np.linalg.lstsq(a, np.array([weight_n, moment[0], moment[1], 0.0]), rcond=None)[0]


def offset_moment(p: SimParams, com_offset_m: tuple[float, float]) -> np.ndarray:
    """The (roll, pitch) moment the rotors must give to hold a centre of mass at ``com_offset_m``
    (N m): the weight's moment about the rotors' centre, reversed."""
    x, y = com_offset_m
    return np.array([-y * p.weight_n, x * p.weight_n])


def loaded_params(
    vehicle: Vehicle,
    p: SimParams,
    payload_kg: float = 0.0,
    com_offset_m: tuple[float, float] = NO_OFFSET,
    name: str | None = None,
) -> SimParams:
    """``p`` with ``payload_kg`` added to the mass (``p`` itself without a payload), after checking
    that the loaded vehicle hovers with margin and trims ``com_offset_m``; raises InvalidValueError
    saying the limit (``name``: the vehicle's name in messages, default its own)."""
    payload, (x, y) = check_load(payload_kg, com_offset_m)
    name = name or vehicle.name
    if payload == 0 and x == 0 and y == 0:
        return p
    loaded = replace(p, mass_kg=p.mass_kg + payload) if payload > 0 else p
    n = vehicle.n_rotors
    full = p.kt * p.omega_max**2  # one rotor's full-throttle thrust, N
    if loaded.weight_n > THRUST_MARGIN * n * full:
        most = THRUST_MARGIN * n * full / 9.80665 - p.mass_kg
        raise InvalidValueError(
            f"payload {payload:g} kg: {name} would weigh {loaded.mass_kg:.3g} kg and need {loaded.weight_n:.3g} N "
            f"to hover, more than {THRUST_MARGIN:.0%} of its rotors' {n * full:.3g} N at full throttle "
            f"(at most {max(most, 0.0):.3g} kg)"
        )
    problem = _trim_problem(vehicle, loaded, (x, y))
    if problem is not None:
        lo, hi = 0.0, 1.0  # the largest fraction of the offset that trims (zero offset does)
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if _trim_problem(vehicle, loaded, (mid * x, mid * y)) else (mid, hi)
        raise InvalidValueError(
            f"centre-of-mass offset {x:g},{y:g} m: {name} with {payload:g} kg of payload cannot be trimmed: "
            f"{problem} (at most about {lo * math.hypot(x, y):.2g} m in this direction)"
        )
    return loaded


def _trim_problem(vehicle: Vehicle, p: SimParams, com_offset_m: tuple[float, float]) -> str | None:
    """Why healthy rotors of ``p`` cannot trim ``com_offset_m``, or None when they can."""
    n = vehicle.n_rotors
    full = p.kt * p.omega_max**2
    thrusts = trim_thrusts(vehicle, np.full(n, p.kt), np.full(n, p.kq), p.weight_n, offset_moment(p, com_offset_m))
    low, high = int(np.argmin(thrusts)), int(np.argmax(thrusts))
    if thrusts[low] <= 0:
        return f"rotor {low + 1} would need {thrusts[low]:.3g} N of thrust (a rotor only lifts)"
    if thrusts[high] > THRUST_MARGIN * full:
        return (f"rotor {high + 1} would need {thrusts[high]:.3g} N to hover, more than {THRUST_MARGIN:.0%} of its "
                f"{full:.3g} N at full throttle")
    u = (np.sqrt(thrusts / p.kt) - p.omega_idle) / (p.omega_max - p.omega_idle)
    for axis, c in zip(("roll", "pitch"), vehicle.allocation[:2] @ u):  # the trim commands
        if abs(c) > p.rate_int_lim:
            return f"it needs a {axis} command of {c:+.2f}, more than the rate integrator's limit {p.rate_int_lim:.2g}"
    return None
