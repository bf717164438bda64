"""What a replay emits: one :class:`Estimate` per window, :class:`Event` on decisions, a final
:class:`Summary`. Every sink receives these same objects."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from propwatch.errors import InvalidValueError

EVENT_KINDS = ("damage_declared", "damage_cleared")
VERDICTS = ("damaged", "healthy", "inconclusive")
#: The summary sentence mentions unfamiliar windows from this share of the windows on.
UNFAMILIAR_NOTE = 0.1
#: A sym_asym cut reads as asymmetric when |c1 - c2| > this fraction of c1 + c2.
ASYMMETRIC_RATIO = 0.25


def _num(x: float | None) -> float | None:
    """JSON-safe float: NaN and None become None."""
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) else x


@dataclass(frozen=True)
class Estimate:
    """The detector's output for one window.

    ``t`` is the window's end time (seconds from the log's start), ``index`` its number in the
    replay (0 first), ``type_probs`` maps each family in ``FAMILIES`` order to its probability,
    cut estimates are NaN where the most likely family has none, ``rotor_probs`` lists rotor 1
    first, ``latency_ms`` is the wall time the detector took on this window, ``features`` the
    window's feature vector, ``trim`` the model's trim history less its healthy trim (torque
    roll, pitch, yaw; None for a model without one). A healthy-only model's ``type_probs`` are
    ``none`` and ``damaged`` and its ``rotor_probs`` empty. ``unfamiliar``: the window is unlike
    every window the cascade was trained on; ``change``: where a novel window moved most.
    """

    t: float
    index: int
    type_probs: dict[str, float]
    cut_sum_mm: float
    cut_diff_mm: float
    rotor_probs: list[float]
    latency_ms: float
    features: np.ndarray = field(repr=False, compare=False)
    trim: tuple[float, float, float] | None = field(default=None, repr=False, compare=False)
    unfamiliar: bool = False
    change: str | None = None

    @property
    def detection_only(self) -> bool:
        return "damaged" in self.type_probs

    @property
    def family(self) -> str:
        """The most likely family (``damaged`` for a healthy-only model's damaged window)."""
        return max(self.type_probs, key=lambda f: self.type_probs[f])

    @property
    def damage_prob(self) -> float:
        """Probability that some propeller is damaged (1 - P(none))."""
        return 1.0 - float(self.type_probs["none"])

    @property
    def rotor(self) -> int | None:
        """The most likely rotor, 1-based; None without a rotor stage."""
        return int(np.argmax(self.rotor_probs)) + 1 if len(self.rotor_probs) else None

    def to_dict(self) -> dict[str, Any]:
        """The JSON lines object (``kind`` = ``estimate``); features are left out."""
        return {
            "kind": "estimate",
            "t": float(self.t),
            "index": int(self.index),
            "type_probs": {f: float(p) for f, p in self.type_probs.items()},
            "cut_sum_mm": _num(self.cut_sum_mm),
            "cut_diff_mm": _num(self.cut_diff_mm),
            "rotor_probs": [float(p) for p in self.rotor_probs],
            "latency_ms": float(self.latency_ms),
            "unfamiliar": bool(self.unfamiliar),
            "change": self.change,
        }


@dataclass(frozen=True)
class Event:
    """A decision: ``event`` is ``damage_declared`` or ``damage_cleared`` at window end ``t``."""

    t: float
    event: str
    rotor: int | None
    family: str | None
    cut_sum_mm: float | None
    cut_diff_mm: float | None

    def __post_init__(self) -> None:
        if self.event not in EVENT_KINDS:
            raise InvalidValueError(f"event must be one of {', '.join(EVENT_KINDS)}, got {self.event!r}")

    def to_dict(self) -> dict[str, Any]:
        """The JSON lines object (``kind`` = ``event``)."""
        return {
            "kind": "event",
            "t": float(self.t),
            "event": self.event,
            "rotor": self.rotor,
            "family": self.family,
            "cut_sum_mm": _num(self.cut_sum_mm),
            "cut_diff_mm": _num(self.cut_diff_mm),
        }


@dataclass(frozen=True)
class Summary:
    """The verdict over a whole replay.

    ``verdict`` is ``damaged``, ``healthy`` or ``inconclusive``; rotor, family and the cut
    estimates (mean and std over the windows that voted for the declared damage) are None when
    nothing was declared. ``first_detected_s`` is the flight time of the first declaration.
    ``cut_sum_trained_max_mm`` is the largest cut sum the model was trained on for the declared
    family (None when unknown): an estimate above it is an extrapolation, and says so.
    """

    verdict: str
    rotor: int | None
    family: str | None
    cut_sum_mm: float | None
    cut_sum_std: float | None
    cut_diff_mm: float | None
    cut_diff_std: float | None
    first_detected_s: float | None
    n_windows: int
    damaged_fraction: float
    cut_sum_trained_max_mm: float | None = None
    detection_only: bool = False  # a healthy-only model: no type, size or rotor
    unfamiliar_fraction: float = 0.0  # share of windows unlike the cascade's training windows
    change: str | None = None  # where the windows that voted for damage moved most
    from_unfamiliar: bool = False  # rotor, family and cuts rest on windows unlike the training flights

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise InvalidValueError(f"verdict must be one of {', '.join(VERDICTS)}, got {self.verdict!r}")

    def to_dict(self) -> dict[str, Any]:
        """The JSON lines object (``kind`` = ``summary``), the last line of a replay."""
        return {
            "kind": "summary",
            "verdict": self.verdict,
            "rotor": self.rotor,
            "family": self.family,
            "cut_sum_mm": _num(self.cut_sum_mm),
            "cut_sum_std": _num(self.cut_sum_std),
            "cut_diff_mm": _num(self.cut_diff_mm),
            "cut_diff_std": _num(self.cut_diff_std),
            "first_detected_s": _num(self.first_detected_s),
            "n_windows": int(self.n_windows),
            "damaged_fraction": float(self.damaged_fraction),
            "cut_sum_trained_max_mm": _num(self.cut_sum_trained_max_mm),
            "detection_only": self.detection_only,
            "unfamiliar_fraction": float(self.unfamiliar_fraction),
            "change": self.change,
            "from_unfamiliar": self.from_unfamiliar,
        }

    @property
    def extrapolated(self) -> bool:
        """True when the cut-sum estimate is above the largest cut the model was trained on."""
        top = _num(self.cut_sum_trained_max_mm)
        return top is not None and _num(self.cut_sum_mm) is not None and self.cut_sum_mm > top

    @property
    def beyond_training(self) -> str:
        """``above the 80 mm it was trained on`` when the estimate is extrapolated, else ``""``."""
        return f"above the {self.cut_sum_trained_max_mm:.0f} mm it was trained on" if self.extrapolated else ""

    @property
    def damage_type(self) -> str | None:
        """``symmetric`` or ``asymmetric`` for the sym_asym family (asymmetric when the tips'
        estimated difference exceeds ``ASYMMETRIC_RATIO`` of their sum), else the family name."""
        if self.family != "sym_asym":
            return self.family
        if _num(self.cut_sum_mm) is None or _num(self.cut_diff_mm) is None:
            return "symmetric or asymmetric"
        return "asymmetric" if self.cut_diff_mm > ASYMMETRIC_RATIO * self.cut_sum_mm else "symmetric"

    def sentence(self) -> str:
        """The verdict as one line, e.g. ``rotor 1: asymmetric damage, cut sum 14.8 mm ...``."""
        unfamiliar = (f"; {100 * self.unfamiliar_fraction:.0f}% of windows unlike the model's training flights"
                      if self.unfamiliar_fraction >= UNFAMILIAR_NOTE else "")
        if self.verdict != "damaged":
            pct = 100.0 * self.damaged_fraction
            word = "no damage detected" if self.verdict == "healthy" else "inconclusive"
            return f"{word} ({pct:.0f}% of {self.n_windows} windows looked damaged{unfamiliar})"
        if self.detection_only:
            parts = ["damage detected (a healthy-only model: type, size and rotor not available)"]
            if self.first_detected_s is not None:
                parts.append(f"first detected at {self.first_detected_s:.1f} s")
            if self.change:
                parts.append(f"largest change: {self.change}")
            return ", ".join(parts)
        parts = [f"rotor {self.rotor}: {self.damage_type} damage"]
        if _num(self.cut_sum_mm) is not None:
            beyond = f"; {self.beyond_training}" if self.extrapolated else ""
            parts.append(f"cut sum {self.cut_sum_mm:.1f} mm (std {self.cut_sum_std or 0.0:.1f}{beyond})")
        if _num(self.cut_diff_mm) is not None:
            parts.append(f"difference {self.cut_diff_mm:.1f} mm (std {self.cut_diff_std or 0.0:.1f})")
        if self.first_detected_s is not None:
            parts.append(f"first detected at {self.first_detected_s:.1f} s")
        caution = ("; every damaged window was unlike the model's training flights: take type, size and rotor with caution"
                   if self.from_unfamiliar else "")
        return ", ".join(parts) + (caution or unfamiliar)
