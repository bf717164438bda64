"""Windows and labels from many flights, with augmentation and splits that respect flights."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.flight import Flight
from propwatch.labels import FAMILIES, DamageLabel
from propwatch.models.augment import augment, healthy_trim
from propwatch.models.features import FeatureConfig, window_times
from propwatch.progress import Progress, notify
from propwatch.vehicle import Vehicle


@dataclass(frozen=True)
class Dataset:
    """One row per window. ``family`` indexes FAMILIES; ``rotor`` is 1-based (0 when healthy);
    ``cut_sum``/``cut_diff`` are mm (NaN where the label has no mm); ``flight`` indexes
    ``flight_names``/``labels`` (the source flight: augmented copies keep their source's
    index so a split by flight never separates them); ``copy`` is 0 for the recorded flight
    and k for its k-th augmented copy."""

    features: np.ndarray
    t_end: np.ndarray
    family: np.ndarray
    rotor: np.ndarray
    cut_sum: np.ndarray
    cut_diff: np.ndarray
    flight: np.ndarray
    copy: np.ndarray
    flight_names: tuple[str, ...]
    labels: tuple[DamageLabel, ...]

    def __len__(self) -> int:
        return int(self.features.shape[0])

    def subset(self, mask: np.ndarray) -> Dataset:
        """The rows selected by a boolean mask or index array (flight tables kept)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        for k, v in kw.items():
            if isinstance(v, np.ndarray):
                kw[k] = v[mask]
        return Dataset(**kw)

    @property
    def runs(self) -> np.ndarray:
        """(W,) one number per flight and augmented copy: the rows of one run are one flight's
        consecutive windows (histories run over each on its own)."""
        return self.flight * (int(self.copy.max(initial=0)) + 1) + self.copy

    @property
    def families_present(self) -> tuple[str, ...]:
        return tuple(FAMILIES[i] for i in sorted(set(self.family.tolist())))


def flight_name(flight: Flight, index: int) -> str:
    """A flight's display name: its source path's file name, else ``<index>:<label>``."""
    path = flight.source.path
    if path:
        return path.replace("\\", "/").rsplit("/", 1)[-1]
    return f"{index:02d}:{flight.label}" if flight.label is not None else f"flight-{index}"


def check_vehicles(flights: Sequence[Flight]) -> Vehicle:
    """The one vehicle layout all flights share; InvalidValueError naming the odd one out."""
    if not flights:
        raise InvalidValueError("no flights to build a dataset from")
    v = flights[0].vehicle
    for i, f in enumerate(flights[1:], 1):
        if f.vehicle.n_rotors != v.n_rotors or not np.allclose(f.vehicle.rotor_xy, v.rotor_xy) or not np.array_equal(
            f.vehicle.spin, v.spin
        ):
            raise InvalidValueError(
                f"flight {flight_name(f, i)} is of vehicle {f.vehicle.name!r}, the others of {v.name!r}: "
                "train one model per vehicle layout"
            )
    return v


def build_dataset(
    flights: Sequence[Flight],
    config: FeatureConfig,
    augmentation: str = "symmetry",
    progress: Progress | None = None,
) -> Dataset:
    """Features and labels of every window of every flight, plus augmented copies.

    Each flight needs a damage label (``Flight.label``) and the config's signals. A damaged
    flight's copy onto a rotor is skipped when the set already holds a recorded flight with
    that damage on that rotor (a campaign flown on every rotor needs no augmentation);
    healthy flights are always copied. Copies keep the healthy flights' mean signal (the
    vehicle's trim, see :mod:`propwatch.models.augment`) in place: the flights are taken to be
    of one airframe, as a model is trained per vehicle.
    """
    vehicle = check_vehicles(flights)
    names = tuple(flight_name(f, i) for i, f in enumerate(flights))
    recorded = {str(f.label) for f in flights if f.label is not None}
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("features", "t_end", "family", "rotor", "sum", "diff", "flight", "copy")}
    for i, fl in enumerate(flights):
        if fl.label is None:
            raise InvalidValueError(
                f"flight {names[i]} has no damage label; set one when converting (--label none, "
                "--label asymmetric:0:15@1) so it can be used for training or evaluation"
            )
    healthy = {i: config.signal_matrix(fl) for i, fl in enumerate(flights) if not fl.label.damaged}  # type: ignore[union-attr]
    trim = healthy_trim([m for m, _ in healthy.values()])
    for i, fl in enumerate(flights):
        matrix, t = healthy.pop(i) if i in healthy else config.signal_matrix(fl)
        keep = config.gap_free(fl, t)
        t_end = window_times(t, config.window, config.stride)[keep]
        for k, (m, label) in enumerate(augment(matrix, config.signals, vehicle, fl.label, augmentation, trim)):  # type: ignore[arg-type]
            if k and label.damaged and str(label) in recorded:
                continue
            f = config.matrix_features(m)[keep]
            n = f.shape[0]
            parts["features"].append(f)
            parts["t_end"].append(t_end)
            parts["family"].append(np.full(n, FAMILIES.index(label.family)))
            parts["rotor"].append(np.full(n, label.rotor or 0))
            s, d = label.cut_sum_mm, label.cut_diff_mm
            parts["sum"].append(np.full(n, np.nan if s is None else s))
            parts["diff"].append(np.full(n, np.nan if d is None else d))
            parts["flight"].append(np.full(n, i))
            parts["copy"].append(np.full(n, k))
        notify(progress, "features", i + 1, len(flights))
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    return Dataset(
        cat["features"],
        cat["t_end"],
        cat["family"].astype(np.int64),
        cat["rotor"].astype(np.int64),
        cat["sum"],
        cat["diff"],
        cat["flight"].astype(np.int64),
        cat["copy"].astype(np.int64),
        names,
        tuple(f.label for f in flights),  # type: ignore[misc]
    )
