"""Cascade designs: which input blocks each stage takes, and the few settings that go with them.

A :class:`Design` names the blocks (:mod:`propwatch.models.inputs`) of the type, size and rotor
stages and of the optional family stage (P(family | damaged), see
:mod:`propwatch.models.cascade`), the linear SVMs' C, how many MLPs a size estimate averages
and how many windows the trim history spans. Named presets:

- ``paper``: exactly the paper's cascade: every stage on the paper's features (band energies and
  torque moments; 222 inputs with all signals), C = 0.1, one MLP, no trim history.
- ``default``: the paper's features plus log band energies, logs of the torque moments, the size
  of the roll/pitch trim and a 50-window trim history, C = 0.03, three MLPs a size estimate.
  With ``cross`` the rotor stage also takes the cross block averaged over the same 50 windows.
  A family stage takes the type stage's inputs and the log band energies averaged over the
  same 50 windows. The type stage keeps each window's own bands: on real flights with a few
  recordings per condition, a flight's averaged spectrum tells the recordings apart as well as
  healthy from damaged, while among damaged windows it tells the cut's family.
  The trim history is measured from the training flights' healthy trim: calibrate the model
  (``propwatch calibrate``) on the vehicle it watches.
- ``portable``: ``default`` without the trim history, for a model that watches airframes it was
  not trained on (the built-in model does).

Each preset's rotor stage also takes the cross block when the feature config has one. Blocks a
flight's features cannot feed (torque blocks of an IMU-only model) are left out when a design
is fitted to a feature config (:meth:`Design.for_features`), and a family stage that loses a
block is left out whole; models store the fitted design.
docs/model.md says why each addition is there; docs/results.md what each preset measures.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

from propwatch.errors import InvalidValueError
from propwatch.models.features import FeatureConfig
from propwatch.models.inputs import available, block

#: The stages a design gives inputs to; a design may leave ``family`` out (no inputs).
STAGES = ("type", "family", "size", "rotor")


@dataclass(frozen=True)
class Design:
    """The inputs of every stage and the settings that go with them."""

    name: str
    type_inputs: tuple[str, ...]
    size_inputs: tuple[str, ...]
    rotor_inputs: tuple[str, ...]
    family_inputs: tuple[str, ...] = ()  # none: the type stage splits the damage families itself
    svm_c: float = 0.1
    mlp_members: int = 1
    trim_windows: int = 0

    def __post_init__(self) -> None:
        for stage in STAGES:
            names = tuple(getattr(self, f"{stage}_inputs"))
            for n in names:
                block(n)  # unknown names are refused
            if (not names and stage != "family") or len(set(names)) != len(names):
                raise InvalidValueError(f"design {self.name!r}: the {stage} stage needs distinct input blocks")
            object.__setattr__(self, f"{stage}_inputs", names)
        if not self.svm_c > 0:
            raise InvalidValueError(f"design {self.name!r}: the SVMs' C must be positive, got {self.svm_c}")
        if self.mlp_members < 1:
            raise InvalidValueError(f"design {self.name!r}: mlp_members must be at least 1, got {self.mlp_members}")
        if self.trim_windows < 0:
            raise InvalidValueError(f"design {self.name!r}: trim_windows must be 0 (off) or more, got {self.trim_windows}")

    def inputs(self, stage: str) -> tuple[str, ...]:
        return getattr(self, f"{stage}_inputs")

    def for_features(self, config: FeatureConfig) -> Design:
        """This design with the blocks ``config``'s features cannot feed left out (and no trim
        history without torque); refused when a stage is left with no input."""
        trim = self.trim_windows if config.has_torque else 0
        kept = {
            f"{s}_inputs": tuple(n for n in self.inputs(s) if available(n, config, trim > 0)) for s in STAGES
        }
        if kept["family_inputs"] != self.family_inputs:  # the family stage takes all its blocks or is left out
            kept["family_inputs"] = ()
        for s in STAGES:
            if not kept[f"{s}_inputs"] and s != "family":
                raise InvalidValueError(
                    f"design {self.name!r}: signals {','.join(config.signals)} feed none of the {s} stage's inputs"
                )
        return replace(self, trim_windows=trim, **kept)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for s in STAGES:
            d[f"{s}_inputs"] = list(d[f"{s}_inputs"])
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Design:
        try:
            return cls(
                str(d["name"]),
                *(tuple(str(n) for n in d[f"{s}_inputs"]) for s in ("type", "size", "rotor")),
                family_inputs=tuple(str(n) for n in d.get("family_inputs", ())),  # absent before format 12
                svm_c=float(d["svm_c"]),
                mlp_members=int(d["mlp_members"]),
                trim_windows=int(d["trim_windows"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidValueError(f"bad cascade design ({type(exc).__name__}: {exc})") from None


_PAPER_FEATURES = ("bands", "torque_moments")
_DEFAULT_TYPE = (
    "log_bands", "log_torque_spread", "log_trim_size", "bands", "torque_moments", "trim_size",
    "log_trim_history_size", "trim_history_size",
)

PRESETS: dict[str, Design] = {
    "paper": Design("paper", _PAPER_FEATURES, _PAPER_FEATURES, ("bands", "cross", "torque_moments")),
    "default": Design(
        "default",
        type_inputs=_DEFAULT_TYPE,
        size_inputs=("log_bands", "torque_moments", "trim_size", "trim_history_size"),
        rotor_inputs=("log_bands", "cross", "torque_moments", "trim_history", "cross_history"),
        family_inputs=(*_DEFAULT_TYPE, "log_bands_history"),
        svm_c=0.03,
        mlp_members=3,
        trim_windows=50,
    ),
}
PRESETS["portable"] = Design(
    "portable",
    type_inputs=("log_bands", "log_torque_spread", "log_trim_size", "bands", "torque_moments", "trim_size"),
    size_inputs=("log_bands", "torque_moments", "trim_size"),
    rotor_inputs=("log_bands", "cross", "torque_moments"),
    svm_c=0.03,
    mlp_members=3,
)


def design(name: str | Design) -> Design:
    """A preset by name (a Design is returned as it is)."""
    if isinstance(name, Design):
        return name
    if name not in PRESETS:
        raise InvalidValueError(f"unknown cascade preset {name!r}: use one of {', '.join(PRESETS)}")
    return PRESETS[name]
