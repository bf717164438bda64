"""Damage labels and their one text syntax.

``none``, ``symmetric:20:20@1``, ``asymmetric:0:15@1``, ``longitudinal:30:30@2``: the damage
type, the cut of each blade tip in mm and the rotor (numbered as the Vehicle numbers them).
Datasets that do not give millimetres keep their own severity and unit:
``asymmetric:severity=10%@3`` (UAV-FD's percent of blade removed) or
``asymmetric:severity=164code@1``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from propwatch.errors import InvalidValueError

DAMAGE_TYPES = ("none", "symmetric", "asymmetric", "longitudinal")
#: The cascade's damage families: symmetric and asymmetric cuts share one estimator.
FAMILIES = ("none", "sym_asym", "longitudinal")
#: The classes of a healthy-only model's predictions: healthy, or damaged of unknown type.
DETECTION = ("none", "damaged")

_SYNTAX = (
    "expected 'none', 'TYPE:CUT1:CUT2@ROTOR' (e.g. 'asymmetric:0:15@1') or "
    "'TYPE:severity=VALUEUNIT@ROTOR' (e.g. 'asymmetric:severity=10%@3'), "
    "TYPE one of symmetric, asymmetric, longitudinal"
)
_MM = re.compile(r"^(?P<type>[a-z]+):(?P<c1>[0-9.]+):(?P<c2>[0-9.]+)@(?P<rotor>[0-9]+)$")
_SEVERITY = re.compile(
    r"^(?P<type>[a-z]+):severity=(?P<value>[0-9.]+)(?P<unit>[^@]*)@(?P<rotor>[0-9]+)$"
)


@dataclass(frozen=True)
class DamageLabel:
    """What is wrong with which propeller; ``DamageLabel.none()`` for a healthy vehicle."""

    type: str
    cut_mm: tuple[float, float] | None = None
    rotor: int | None = None
    severity: float | None = None
    severity_unit: str | None = None

    def __post_init__(self) -> None:
        if self.type not in DAMAGE_TYPES:
            raise InvalidValueError(f"unknown damage type {self.type!r}: {_SYNTAX}")
        if self.type == "none":
            if self.cut_mm not in (None, (0.0, 0.0)) or self.rotor is not None:
                raise InvalidValueError("a 'none' label has no cut and no rotor")
            object.__setattr__(self, "cut_mm", None)
            return
        if self.rotor is None or self.rotor < 1:
            raise InvalidValueError(f"damage label {self.type!r} needs a rotor number >= 1")
        if (self.cut_mm is None) == (self.severity is None):
            raise InvalidValueError("a damage label has either tip cuts in mm or a severity")
        if self.cut_mm is not None:
            c1, c2 = (float(c) for c in self.cut_mm)
            if c1 < 0 or c2 < 0 or c1 + c2 == 0:
                raise InvalidValueError(f"cuts must be >= 0 mm and not both 0, got {c1}:{c2}")
            if self.type == "symmetric" and c1 != c2:
                raise InvalidValueError(f"a symmetric cut has equal tips, got {c1}:{c2}")
            if self.type == "asymmetric" and c1 == c2:
                raise InvalidValueError(f"an asymmetric cut has unequal tips, got {c1}:{c2}")
            object.__setattr__(self, "cut_mm", (c1, c2))

    @classmethod
    def none(cls) -> DamageLabel:
        return cls("none")

    @classmethod
    def parse(cls, text: str) -> DamageLabel:
        """Parse the command-line syntax; raises InvalidValueError with the syntax on failure."""
        text = text.strip().lower()
        if text in ("none", "healthy"):
            return cls.none()
        if m := _MM.match(text):
            try:
                cut = (float(m["c1"]), float(m["c2"]))
            except ValueError:
                raise InvalidValueError(f"bad damage label {text!r}: {_SYNTAX}") from None
            return cls(m["type"], cut, int(m["rotor"]))
        if m := _SEVERITY.match(text):
            try:
                value = float(m["value"])
            except ValueError:
                raise InvalidValueError(f"bad damage label {text!r}: {_SYNTAX}") from None
            return cls(m["type"], None, int(m["rotor"]), value, m["unit"] or "unitless")
        raise InvalidValueError(f"bad damage label {text!r}: {_SYNTAX}")

    def __str__(self) -> str:
        if self.type == "none":
            return "none"
        if self.cut_mm is not None:
            return f"{self.type}:{_num(self.cut_mm[0])}:{_num(self.cut_mm[1])}@{self.rotor}"
        unit = "" if self.severity_unit == "unitless" else self.severity_unit
        return f"{self.type}:severity={_num(self.severity)}{unit}@{self.rotor}"

    @property
    def damaged(self) -> bool:
        return self.type != "none"

    @property
    def family(self) -> str:
        """``none``, ``sym_asym`` or ``longitudinal``: the cascade's first-stage classes."""
        return {"none": "none", "longitudinal": "longitudinal"}.get(self.type, "sym_asym")

    @property
    def cut_sum_mm(self) -> float | None:
        """Sum of both tip cuts (0 for healthy, None when only a severity is known)."""
        if self.type == "none":
            return 0.0
        return None if self.cut_mm is None else self.cut_mm[0] + self.cut_mm[1]

    @property
    def cut_diff_mm(self) -> float | None:
        """Absolute difference of the tip cuts (0 for healthy, None when only a severity is known)."""
        if self.type == "none":
            return 0.0
        return None if self.cut_mm is None else abs(self.cut_mm[0] - self.cut_mm[1])

    def on_rotor(self, rotor: int) -> DamageLabel:
        """The same damage on another rotor (augmentation)."""
        if self.type == "none":
            return self
        return DamageLabel(self.type, self.cut_mm, rotor, self.severity, self.severity_unit)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "cut_mm": list(self.cut_mm) if self.cut_mm is not None else None,
            "rotor": self.rotor,
            "severity": self.severity,
            "severity_unit": self.severity_unit,
            "text": str(self),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DamageLabel:
        try:
            cut = d.get("cut_mm")
            return cls(
                d["type"],
                (float(cut[0]), float(cut[1])) if cut is not None else None,
                d.get("rotor"),
                d.get("severity"),
                d.get("severity_unit"),
            )
        except (KeyError, TypeError, IndexError) as exc:
            raise InvalidValueError(f"bad damage label record {d!r}") from exc


def _num(x: float | None) -> str:
    return f"{x:g}"
