"""Propeller damage models: what a cut does to a rotor's thrust, torque and vibration.

Each rotor of each simulated flight gets a :class:`RotorSet` row: thrust and drag-torque
coefficients, a rotating mass imbalance (a complex phasor, kg m), an aerodynamic imbalance
(one blade lifting more than the other) and a blade-flapping level (a slit's strips, a cut tip's
unsteady vortex).

Models and constants:

- **Symmetric cut** (both tips shortened by ``c``): per blade, thrust falls as
  ``(R'/R)**THRUST_RADIUS_EXPONENT`` and drag torque as ``(R'/R)**TORQUE_RADIUS_EXPONENT``, with
  ``R' = R - c_eff`` and ``c_eff = c - t (1 - exp(-c/t))``: the outer ``t`` (the vehicle's
  ``tip_loss_m``, about one tip chord: 8 mm on the F450's 10-inch blades) carries little load
  because of tip losses, so the first millimetres cost little.
  Momentum theory with geometric similarity would give exponents 4 and 5, but a cut keeps the
  inboard chord and pitch; the paper's observations fix the milder law used here: a 5 mm cut
  costs "around 3 %" (this model: 2.6 %), the damaged rotor's peak leaves the 111 Hz Nyquist
  band only for cuts above 30 mm (30 mm: 105 Hz, 35 mm: 112 Hz, 40 mm: 119 Hz at an 83 Hz
  hover; exponent 4 would put a 20 mm cut past it), and the 0/15 mm propeller peaks at
  84-88 Hz (this model: 86 Hz). No cut is exact: ``CUT_IMPRECISION`` makes the second tip 20 %
  (at most ``CUT_IMPRECISION_MAX_M``, 4 mm) longer than asked, leaving a small imbalance that
  grows with the cut, so the damaged rotor's peak stands out as the paper shows.
- **Asymmetric cut** (tips ``c1 != c2``): the same per-blade losses (the rotor's coefficient is
  the blades' mean); a mass imbalance ``U = lambda * |m(c1_eff) - m(c2_eff)|`` with
  ``m(c) = R c - c**2 / 2`` the first moment of a removed tip of linear density ``lambda``
  (``blade_tip_density_kg_m``) and the effective cuts of the thrust law: the outer ``t`` of a
  blade is its rounded, thinnest end, which carries little mass as it carries little load. A
  5 mm cut then removes a quarter of the moment a blade of uniform density to its tip would
  lose, so the smallest asymmetric cut's 1/rev line sits near the healthy propellers' own, as
  the paper reports of its 0/5 mm propeller (its vibration "low in energy, as the mass
  imbalance is low"). The imbalance rotates at 1/rev with force ``U w**2``; and an
  aerodynamic imbalance: the blades' thrusts differ by ``T |f1 - f2| / (f1 + f2)`` at 0.7 R,
  a hub moment rotating at 1/rev. For the real 0/15 mm propeller U = 2.7e-5 kg m, 7.5 N at hover.
  A cut tip is square where the blade's own tip is shaped, and sheds its tip vortex unsteadily:
  the blades' thrust difference also fluctuates from one revolution to the next, with the
  flapping's narrowband random envelope (below) and ``TIP_UNSTEADY`` times the steady
  difference (rms, as a vertical 1/rev force and a hub moment), at most ``TIP_UNSTEADY_MAX`` of
  the rotor's thrust: the vortex is the tip's, whatever the cut's depth (without the bound the
  carbon quad's deep cut grows its acc-z 1/rev line ten times more than its real log does,
  ``benchmarks/check_carbon.py``). A small asymmetric cut then
  shows a slit's broadened line beside its own steady one, which is how the paper's 0/5 mm
  propeller is taken for a longitudinal slit half the time; the factor is calibrated on the
  paper's per-propeller table (``benchmarks/check_models.py --only paper``). A symmetric cut
  gets it from its imprecise second tip.
- **Longitudinal cut** (slits of depth ``c`` along both blades): no mass or area lost. The slit
  blade twists to a higher pitch angle (the paper's conjecture for its lower peak frequency):
  thrust and torque rise by ``LONG_TWIST_GAIN * s`` with ``s`` the mean slit depth over the blade
  length, so the damaged rotor slows down a little (about 3 % for 40 mm slits); the loose strips
  flap, mostly out of the rotor plane: a vertical 1/rev force and a rotating hub moment (the
  blades lifting unequally at 0.7 R) of ``LONG_FLAP_THRUST * s`` times the rotor thrust, plus a
  smaller in-plane dynamic imbalance ``LONG_FLAP_IMBALANCE * s`` (kg m, rms), all with one
  narrowband random envelope (``FLAP_BANDWIDTH_HZ``): the peak grows with the slit and is
  broader than an imbalance's line, and the energy is mostly in acc z and gyro x/y.
- **Every rotor** has k_T and k_Q a little off nominal (its airframe's motor tolerances), keeps a residual imbalance (``residual_imbalance_kg_m`` times a log-normal
  spread of 30 %, random phase), a 1 % aerodynamic imbalance and a 2/rev vertical blade-passing
  force of ``BLADE_PASS_THRUST`` of its thrust: a healthy flight also peaks at its rotor
  frequencies (and the 2/rev aliases to about 50 Hz in a 222 Hz log).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.labels import DamageLabel
from propwatch.sim.airframe import PROPELLER_SPREAD, Airframe
from propwatch.sim.params import SimParams
from propwatch.vehicle import Vehicle

THRUST_RADIUS_EXPONENT = 2.5
TORQUE_RADIUS_EXPONENT = 3.5
CUT_IMPRECISION = 0.20
CUT_IMPRECISION_MAX_M = 0.004
LONG_TWIST_GAIN = 0.20
LONG_FLAP_IMBALANCE = 3.5e-5  # kg m rms per unit slit fraction
LONG_FLAP_THRUST = 0.60
FLAP_BANDWIDTH_HZ = 4.0
BLADE_PASS_THRUST = 0.02
RESIDUAL_AERO = 0.01
AERO_RADIUS_FRACTION = 0.7
TIP_UNSTEADY = 3.0
TIP_UNSTEADY_MAX = 0.04


@dataclass(frozen=True)
class RotorSet:
    """Per-flight, per-rotor coefficients, arrays of shape (B, n)."""

    kt: np.ndarray
    kq: np.ndarray
    imbalance: np.ndarray  # complex, kg m, phase = angle of the heavy side at rotor angle 0
    aero: np.ndarray  # complex, thrust-difference fraction between the blades
    flap_imbalance: np.ndarray  # kg m rms of the flapping dynamic imbalance
    flap_thrust: np.ndarray  # rms fraction of thrust of the flapping vertical force
    blade_pass: np.ndarray  # complex, 2/rev vertical force as a fraction of thrust


def check_label(label: DamageLabel, vehicle: Vehicle) -> None:
    """Raise InvalidValueError when ``label`` cannot be simulated on this vehicle."""
    if not label.damaged:
        return
    if label.cut_mm is None:
        raise InvalidValueError(
            f"the simulator needs tip cuts in mm, got {label}: write e.g. 'asymmetric:0:15@1'"
        )
    vehicle.check_label(label)


def effective_cut(c: float, tip_loss: float) -> float:
    """The aerodynamically effective part of a tip cut ``c`` (m) on a blade whose outer
    ``tip_loss`` (m) carries little load: see the module docstring."""
    return c - tip_loss * (1.0 - np.exp(-c / tip_loss))


def _tip_moment(c: float, radius: float) -> float:
    return radius * c - c * c / 2


def rotor_set(
    labels: list[DamageLabel], airframes: list[Airframe], n_rotors: int, p: SimParams, rngs: list[np.random.Generator]
) -> RotorSet:
    """Coefficients for a batch of flights, one label, airframe and generator per flight."""
    b = len(labels)
    shape = (b, n_rotors)
    kt = np.full(shape, p.kt)
    kq = np.full(shape, p.kq)
    imbalance = np.zeros(shape, complex)
    aero = np.zeros(shape, complex)
    flap_i = np.zeros(shape)
    flap_t = np.zeros(shape)
    blade_pass = np.zeros(shape, complex)
    radius = p.prop_radius_m
    blade = p.prop_radius_m - p.prop_hub_radius_m
    for i, (label, frame, rng) in enumerate(zip(labels, airframes, rngs)):
        # The airframe's healthy propellers keep their own terms in every flight; a cut propeller
        # is another propeller, with its own, drawn for the flight.
        phase = frame.propeller_phase.copy()
        spread = frame.propeller_spread.copy()
        swapped_phase = rng.uniform(0, 2 * np.pi, (3, n_rotors))
        swapped_spread = np.exp(rng.normal(0.0, PROPELLER_SPREAD, n_rotors))
        if label.damaged:
            r = int(label.rotor) - 1
            phase[:, r], spread[r] = swapped_phase[:, r], swapped_spread[r]
        kt[i] *= 1 + frame.kt_tolerance
        kq[i] *= 1 + frame.kq_tolerance
        imbalance[i] = p.residual_imbalance_kg_m * spread * np.exp(1j * phase[0])
        aero[i] = RESIDUAL_AERO * np.exp(1j * phase[1])
        blade_pass[i] = BLADE_PASS_THRUST * np.exp(1j * phase[2])
        if not label.damaged:
            continue
        c1, c2 = (c / 1000 for c in label.cut_mm)
        if label.type == "longitudinal":
            s = (c1 + c2) / 2 / blade
            kt[i, r] *= 1 + LONG_TWIST_GAIN * s
            kq[i, r] *= 1 + LONG_TWIST_GAIN * s
            flap_i[i, r] = LONG_FLAP_IMBALANCE * s
            flap_t[i, r] = LONG_FLAP_THRUST * s
            continue
        if label.type == "symmetric":
            c2 = c2 + min(CUT_IMPRECISION * c2, CUT_IMPRECISION_MAX_M)
        ce1, ce2 = (effective_cut(c, p.tip_loss_m) for c in (c1, c2))
        rr = np.array([(radius - ce1) / radius, (radius - ce2) / radius])
        f, g = rr**THRUST_RADIUS_EXPONENT, rr**TORQUE_RADIUS_EXPONENT
        kt[i, r] *= f.mean()
        kq[i, r] *= g.mean()
        # The heavy side is the longer blade; its direction is random with respect to rotor angle 0.
        heavy = np.exp(1j * rng.uniform(0, 2 * np.pi))
        u = p.blade_tip_density_kg_m * abs(_tip_moment(ce1, radius) - _tip_moment(ce2, radius))
        imbalance[i, r] += u * heavy
        difference = abs(f[0] - f[1]) / (f[0] + f[1])
        aero[i, r] += difference * heavy
        flap_t[i, r] = min(TIP_UNSTEADY * difference, TIP_UNSTEADY_MAX)
    return RotorSet(kt, kq, imbalance, aero, flap_i, flap_t, blade_pass)
