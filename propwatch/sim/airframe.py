"""The build of one simulated airframe: the trims every flight of it shares.

The paper flew all 18 propellers on one F450, so its build imperfections (where the centre of
mass sits, the arm twist that tilts the motors, the motors' own tolerances) are the same in
every flight, and so are the healthy propellers it flies with: each carries its own residual
imbalance, aerodynamic asymmetry and blade-passing force, a property of the propeller that a
new flight does not redraw. Only the propeller swapped for a test (a cut one), the battery
placement and the air change from flight to flight. A campaign
therefore flies one airframe (seed 0 unless asked otherwise), and its flights differ in the
per-flight part only. Sizes come from :class:`~propwatch.sim.params.SimParams`
(``cg_offset_m``, ``yaw_trim_n_m``, ``motor_spread``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from propwatch.sim.params import SimParams

#: Mixed into the airframe's seed so an airframe and a flight of the same seed draw different numbers.
_AIRFRAME_STREAM = 0xA1F
#: Log-normal spread of one healthy propeller's residual imbalance about ``residual_imbalance_kg_m``.
PROPELLER_SPREAD = 0.3


@dataclass(frozen=True)
class Airframe:
    """Build trims: centre-of-mass offset, yaw trim torque and per-motor coefficient tolerances."""

    cg_m: np.ndarray  # (2,) centre-of-mass offset from the rotors' centre, x and y (body FRD)
    yaw_trim_n_m: float  # constant yaw torque of the tilted motors
    kt_tolerance: np.ndarray  # (n_rotors,) relative k_T deviation per motor
    kq_tolerance: np.ndarray  # (n_rotors,) relative k_Q deviation per motor
    propeller_phase: np.ndarray  # (3, n_rotors) phases of each healthy propeller's imbalance, aero and blade-pass terms
    propeller_spread: np.ndarray  # (n_rotors,) each healthy propeller's residual imbalance over the nominal


def build_airframe(seed: int, n_rotors: int, p: SimParams) -> Airframe:
    """The airframe of ``seed`` (the same seed, the same build)."""
    rng = np.random.default_rng([_AIRFRAME_STREAM, int(seed)])
    cg = rng.normal(0.0, p.cg_offset_m, 2)
    yaw = float(rng.normal(0.0, p.yaw_trim_n_m))
    tolerance = rng.normal(0.0, p.motor_spread, (2, n_rotors))
    phase = rng.uniform(0, 2 * np.pi, (3, n_rotors))
    spread = np.exp(rng.normal(0.0, PROPELLER_SPREAD, n_rotors))
    return Airframe(cg, yaw, tolerance[0], 2 * tolerance[1], phase, spread)
