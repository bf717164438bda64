"""The detection cascade: damage type, then per damage family the cut size and the damaged rotor.

The type stage, a linear SVM with probabilities, classifies each window as ``none``,
``sym_asym`` or ``longitudinal`` (FAMILIES). A design with a family stage splits P(damaged)
among the damage families by a second linear SVM, trained on the damaged windows alone, when
the data holds two damage families: P(family) = (1 - P(none)) * P(family | damaged). For each
damage family the data holds, MLPs estimate the cut (sum and |difference| of the tip cuts for
``sym_asym``, the sum for ``longitudinal``) and a linear SVM locates the rotor. Which input
blocks each stage takes, the SVMs' C, the MLPs averaged and the trim history come from a
:class:`~propwatch.models.presets.Design` (presets ``paper``, ``default``, ``portable``).

Classes are balanced as the paper does: every class larger than the smallest becomes that many
K-means centroids (``max_per_class`` bounds the count for speed). The estimators train on at
most ``max_per_cut`` random windows of each distinct cut: centroids are smoother than the
windows the estimator sees in flight. A family without training data is recorded as missing
and always gets probability 0.

Per window, the estimates follow the most probable family: ``none`` gives 0 mm; a family
without a size estimate (no mm labels, or longitudinal's difference) gives NaN.
``rotor_probs[:, k]`` is the probability that rotor k+1 is damaged, in the numbering of the
flight's vehicle: the sum over damage families of P(family) * P(rotor | family); it sums to
P(damaged).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from propwatch.errors import IncompatibleFlightError, InvalidValueError, ModelError
from propwatch.flight import Flight
from propwatch.labels import DETECTION, FAMILIES
from propwatch.models.augment import AUGMENTS
from propwatch.models.balance import kmeans_balance
from propwatch.models.blas import single_thread
from propwatch.models.dataset import Dataset, build_dataset, check_vehicles, flight_name
from propwatch.models.features import MIN_RATE_FRACTION, FeatureConfig, slowest_rate
from propwatch.models.inputs import AVERAGED, StageInputs, column_names
from propwatch.models.linear import LinearProb, fit_linear_svm
from propwatch.models.mlp import MLPAverage, train_mlps
from propwatch.models.novelty import NoveltyStage, describe_change, fit_novelty, novelty_blocks
from propwatch.models.presets import STAGES, Design, design
from propwatch.models.transfer import (
    SAME_ROTOR_HZ,
    FeatureAdapter,
    RotorHz,
    fit_adapter,
    parameter_rotor_hz,
    rotor_frequency,
    scaled_config,
)
from propwatch.models.trim import FlightHistory, RunningMean, run_means
from propwatch.progress import Progress, notify
from propwatch.vehicle import Vehicle, rotor_map

log = logging.getLogger(__name__)

#: Estimator outputs per damage family.
ESTIMATES: dict[str, tuple[str, ...]] = {"sym_asym": ("sum", "diff"), "longitudinal": ("sum",)}


@dataclass(frozen=True)
class Predictions:
    """Per-window cascade output; ``type_probs`` columns follow FAMILIES."""

    t_end: np.ndarray  # (W,) seconds, time of each window's last sample
    type_probs: np.ndarray  # (W, 3)
    cut_sum_mm: np.ndarray  # (W,)
    cut_diff_mm: np.ndarray  # (W,) NaN where the family has no estimate
    rotor_probs: np.ndarray  # (W, n_rotors), rotor 1 first, in the flight's vehicle numbering
    features: np.ndarray  # (W, F)
    trim: np.ndarray | None = None  # (W, 3) trim history less the healthy trim; None without one
    classes: tuple[str, ...] = FAMILIES  # what the type_probs columns are (DETECTION for a healthy-only model)
    novelty: np.ndarray | None = None  # (W,) novelty score over its threshold; None without a novelty stage
    unfamiliar: np.ndarray | None = None  # (W,) bool: a cascade's window unlike its training windows
    change: tuple[str, ...] | None = None  # per window, where it moved most from the known windows ("" if not novel)

    def __len__(self) -> int:
        return int(self.t_end.shape[0])

    @property
    def detection_only(self) -> bool:
        """True for a healthy-only model's predictions: P(damage), no type, size or rotor."""
        return self.classes == DETECTION

    @property
    def family(self) -> np.ndarray:
        """(W,) index into ``classes`` of the most probable class."""
        return np.argmax(self.type_probs, axis=1)

    @property
    def rotor(self) -> np.ndarray:
        """(W,) 1-based most probable damaged rotor (0 without a rotor stage)."""
        if self.rotor_probs.shape[1] == 0:
            return np.zeros(len(self), dtype=np.int64)
        return np.argmax(self.rotor_probs, axis=1) + 1


class Cascade:
    """Damage type, size and rotor from flight windows; ``fit`` then ``predict``.

    ``preset`` is a preset name or a :class:`Design`; the blocks ``feature_config`` cannot feed
    are left out (``self.design`` is what the stages take).
    """

    def __init__(
        self,
        feature_config: FeatureConfig | None = None,
        preset: str | Design = "default",
        augment: str = "symmetry",
        seed: int = 0,
        epochs: int = 200,
        max_per_class: int = 5000,
        max_per_cut: int = 4000,
        val_fraction: float = 0.3,
        hidden: tuple[int, ...] = (32, 8, 4),
    ) -> None:
        self.feature_config = feature_config or FeatureConfig()
        self.design = design(preset).for_features(self.feature_config)
        self.augment = augment
        self.seed = seed
        self.epochs = epochs
        self.max_per_class = max_per_class
        self.max_per_cut = max_per_cut
        self.val_fraction = val_fraction
        self.hidden = tuple(hidden)
        if augment not in AUGMENTS:
            raise InvalidValueError(f"unknown augmentation {augment!r}: use one of {', '.join(AUGMENTS)}")

    # ---- fitted state -------------------------------------------------------------------------
    vehicle: Vehicle
    families: tuple[str, ...]  # families the type classifier was trained on
    type_model_: LinearProb
    family_model_: LinearProb | None = None  # P(family | damaged); None: the type stage splits the families
    estimators_: dict[str, MLPAverage]
    rotor_models_: dict[str, LinearProb | int]  # an int: the one rotor seen for that family
    healthy_trim_: np.ndarray  # (3,) mean torque command of the healthy training windows
    summary_: dict[str, Any]
    novelty_: NoveltyStage | None = None  # None in models of format 8 and older
    healthy_profile_: np.ndarray | None = None  # median novelty inputs of the healthy training windows
    adapter_: FeatureAdapter | None = None  # set by calibrate: this vehicle's features onto the training vehicle's
    # Set by calibrate on another vehicle: novelty_ then holds that vehicle's healthy windows and
    # decides healthy against damaged; the stages give type, size and rotor.
    healthy_gate_: bool = False

    @property
    def fitted(self) -> bool:
        return hasattr(self, "type_model_")

    @property
    def missing_families(self) -> tuple[str, ...]:
        self._check_fitted()
        return tuple(f for f in FAMILIES if f not in self.families)

    @property
    def trim_windows(self) -> int:
        """Windows the trim history spans (0: none)."""
        return self.design.trim_windows

    @property
    def uses_trim_history(self) -> bool:
        """Whether the stages get the trim history (a design with one, and torque among the signals)."""
        return self.design.trim_windows > 0

    def params(self) -> dict[str, Any]:
        return {
            "design": self.design.to_dict(),
            "augment": self.augment,
            "seed": self.seed,
            "epochs": self.epochs,
            "max_per_class": self.max_per_class,
            "max_per_cut": self.max_per_cut,
            "val_fraction": self.val_fraction,
            "hidden": list(self.hidden),
        }

    @classmethod
    def from_params(cls, feature_config: FeatureConfig, params: dict[str, Any]) -> Cascade:
        """An unfitted cascade with ``params()``'s settings."""
        return cls(
            feature_config,
            preset=Design.from_dict(params["design"]),
            augment=params["augment"],
            seed=int(params["seed"]),
            epochs=int(params["epochs"]),
            max_per_class=int(params["max_per_class"]),
            max_per_cut=int(params["max_per_cut"]),
            val_fraction=float(params["val_fraction"]),
            hidden=tuple(int(h) for h in params["hidden"]),
        )

    def input_names(self, stage: str) -> tuple[str, ...]:
        """The column names of a stage's (``type``, ``size``, ``rotor``) inputs."""
        return column_names(self.design.inputs(stage), self.feature_config)

    # ---- training ---------------------------------------------------------------------------
    def fit(self, flights: Sequence[Flight], progress: Progress | None = None) -> Cascade:
        """Build the dataset (features, augmentation) from labelled flights and fit every stage."""
        vehicle = check_vehicles(flights)
        ds = build_dataset(flights, self.feature_config, self.augment, progress)
        self.fit_dataset(ds, vehicle, progress)
        healthy = [f for f in flights if f.label is not None and not f.label.damaged]
        self.summary_["rotor_hz"] = rotor_frequency(healthy or list(flights), vehicle).to_dict()
        return self

    def fit_dataset(self, ds: Dataset, vehicle: Vehicle, progress: Progress | None = None) -> Cascade:
        """Fit every stage the data supports on a built dataset; ``progress`` step ``train``."""
        if ds.features.shape[1] != self.feature_config.n_features:
            raise InvalidValueError("dataset features do not match this cascade's feature config")
        present = ds.families_present
        if present == ("none",):
            return self._fit_healthy_only(ds, vehicle, progress)
        if len(present) < 2:
            only = present[0] if present else "no"
            raise InvalidValueError(
                f"training data has only {only!r} windows ({len(ds.flight_names)} flights); the damage-type "
                f"classifier needs healthy flights too, or flights of two damage families"
            )
        steps, done = 1 + 2 * (len(present) - 1), 0
        notify(progress, "train", done, steps)
        self.healthy_trim_ = self._healthy_trim(ds)
        trim = self.dataset_trim(ds)
        inputs = StageInputs(self.feature_config, ds.features, trim)
        inputs.averaged = self._averaged(inputs, None, ds.runs)
        x, fam = kmeans_balance(inputs.stack(self.design.type_inputs), ds.family, self.max_per_class, self.seed)
        type_model = fit_linear_svm(x, fam, self.seed, self.design.svm_c)
        family_model, family_samples = self._fit_family(inputs, ds.family)
        notify(progress, "train", done := done + 1, steps)
        summary: dict[str, Any] = {
            "windows": len(ds),
            "flights": len(ds.flight_names),
            "type_samples": int(x.shape[0]),
            "family_samples": family_samples,
            "families": list(present),
            "missing_families": [f for f in FAMILIES if f not in present],
            "healthy_trim": self.healthy_trim_.tolist() if self.uses_trim_history else None,
            "estimators": {},
            "rotor": {},
        }
        estimators: dict[str, MLPAverage] = {}
        rotor_models: dict[str, LinearProb | int] = {}
        for name in present:
            if name == "none":
                continue
            sel = np.flatnonzero(ds.family == FAMILIES.index(name))
            rotor_models[name], summary["rotor"][name] = self._fit_rotor(
                inputs.stack(self.design.rotor_inputs, sel), ds.rotor[sel]
            )
            notify(progress, "train", done := done + 1, steps)
            mlp = self._fit_estimator(
                name, ds.subset(sel), inputs.stack(self.design.size_inputs, sel),
                lambda f, done=done: notify(progress, "train", done + f, steps),
            )
            if mlp is not None:
                estimators[name], summary["estimators"][name] = mlp
            notify(progress, "train", done := done + 1, steps)
        self.vehicle = vehicle
        self.families = tuple(FAMILIES[int(c)] for c in type_model.classes)
        self.type_model_ = type_model
        self.family_model_ = family_model
        self.estimators_ = estimators
        self.rotor_models_ = rotor_models
        self._fit_novelty(ds, ds.copy >= 0)  # unfamiliar: unlike every window the stages were trained on
        summary["novelty"] = self.novelty_.summary()
        summary["rotor_hz"] = parameter_rotor_hz(vehicle)
        self.summary_ = summary
        return self

    def _fit_healthy_only(self, ds: Dataset, vehicle: Vehicle, progress: Progress | None) -> Cascade:
        """A healthy-only model: the novelty stage on the recorded (not augmented) windows."""
        notify(progress, "train", 0, 1)
        self.healthy_trim_ = self._healthy_trim(ds)
        self._fit_novelty(ds, ds.copy == 0)
        self.vehicle = vehicle
        self.families = ("none",)
        self.type_model_ = None
        self.family_model_ = None
        self.estimators_ = {}
        self.rotor_models_ = {}
        self.summary_ = {
            "windows": int(np.sum(ds.copy == 0)), "flights": len(ds.flight_names), "families": ["none"],
            "missing_families": list(FAMILIES[1:]), "healthy_only": True, "novelty": self.novelty_.summary(),
            "rotor_hz": parameter_rotor_hz(vehicle), "estimators": {}, "rotor": {},
        }
        notify(progress, "train", 1, 1)
        return self

    def _fit_novelty(self, ds: Dataset, rows: np.ndarray) -> None:
        blocks = novelty_blocks(self.feature_config)
        x = StageInputs(self.feature_config, ds.features[rows]).stack(blocks)
        self.novelty_ = fit_novelty(x, ds.flight[rows], blocks)
        healthy = ds.family[rows] == FAMILIES.index("none")
        self.healthy_profile_ = np.median(x[healthy], axis=0) if healthy.any() else None

    @property
    def detection_only(self) -> bool:
        """A healthy-only model: P(damage) from the novelty stage, no type, size or rotor."""
        self._check_fitted()
        return self.type_model_ is None

    def n_rotors_out(self, vehicle: Vehicle) -> int:
        """How many rotor probabilities the predictions for a flight of ``vehicle`` carry (0 for a
        healthy-only model)."""
        return 0 if self.detection_only else vehicle.n_rotors

    def calibrate(self, flights: Sequence[Flight]) -> Cascade:
        """Carry the model to the vehicle of ``flights`` (healthy, of one vehicle with as many
        rotors as the model's): measure its rotor frequency and scale the bands by its ratio to
        the training vehicle's, then map its healthy levels onto the training vehicle's (band
        energies, torque spreads and trims: :mod:`propwatch.models.transfer`). The same vehicle
        gets the ratio 1 and only the levels. Flights labelled damaged are refused; unlabelled
        ones are taken as healthy. Returns self, with what was measured and changed in
        ``summary_["calibration"]``.
        """
        self._check_fitted()
        if not flights:
            raise InvalidValueError("calibration needs at least one healthy flight")
        names = [flight_name(f, i) for i, f in enumerate(flights)]
        for name, flight in zip(names, flights, strict=True):
            if flight.label is not None and flight.label.damaged:
                raise InvalidValueError(f"flight {name} is labelled {flight.label}; calibrate on flights with healthy propellers")
        vehicle = check_vehicles(flights)
        if vehicle.n_rotors != self.vehicle.n_rotors:
            raise IncompatibleFlightError(
                f"the model is for a {self.vehicle.n_rotors}-rotor vehicle; flight {names[0]} has {vehicle.n_rotors} rotors: "
                "a model carries over only to a vehicle with as many rotors; train a healthy-only model on these "
                "flights instead (propwatch train FLIGHTS -o MODEL)"
            )
        if self.healthy_profile_ is None or self.novelty_ is None:
            return self._calibrate_trim(flights, names)
        before = self.summary_.get("calibration", {})
        trained_config = FeatureConfig.from_dict(before["trained_config"]) if "trained_config" in before else self.feature_config
        trained_hz = RotorHz.from_dict(self.summary_.get("rotor_hz"))
        mine = rotor_frequency(flights, vehicle)
        if mine.hz is None:
            raise InvalidValueError(
                f"no hover to measure on {', '.join(names)}: no 1/rev line in the IMU spectrum, and vehicle {vehicle.name!r} "
                "has no mass and thrust coefficient to compute it from; calibrate on flights that hover"
            )
        ratio = 1.0 if trained_hz.hz is None else mine.hz / trained_hz.hz
        if abs(ratio - 1.0) <= SAME_ROTOR_HZ:
            ratio = 1.0
        if ratio == 1.0 and self.healthy_gate_:
            raise InvalidValueError(
                f"this model was carried to {before.get('vehicle', 'another vehicle')} and keeps that vehicle's healthy "
                "windows, not its training windows: calibrate the model as trained"
            )
        # the training rate scaled as the bands are (the same geometry below Nyquist), where the logs allow it
        slowest = slowest_rate(flights, trained_config.streams)
        rate = trained_config.fs if ratio == 1.0 else float(np.floor(trained_config.fs * ratio))
        if slowest < MIN_RATE_FRACTION * rate:
            rate = slowest
        config = scaled_config(trained_config, ratio, rate)
        for name, flight in zip(names, flights, strict=True):  # a refused flight leaves the model as it was
            self.check_flight(flight, name, config)
        features = [config.flight_features(flight)[1] for flight in flights]
        self.feature_config, self.adapter_ = config, None
        f = np.concatenate(features)
        self.adapter_ = fit_adapter(config, self.novelty_.blocks, self.healthy_profile_, f)
        if ratio != 1.0:
            # The type stage's line between healthy and damaged was drawn on another vehicle's
            # flights; these flights show this vehicle's healthy windows.
            x = StageInputs(config, self.adapter_.apply(config, f)).stack(self.novelty_.blocks)
            groups = np.concatenate([np.full(len(g), i) for i, g in enumerate(features)])
            self.novelty_ = fit_novelty(x, groups, self.novelty_.blocks)
        self.healthy_gate_ = ratio != 1.0
        p_damage = [1.0 - self.predict(fl).type_probs[:, 0] for fl in flights]
        self.summary_["calibration"] = {
            "flights": len(flights),
            "windows": int(f.shape[0]),
            "vehicle": vehicle.name,
            "trained_config": trained_config.to_dict(),
            "trained_rotor_hz": trained_hz.to_dict(),
            "rotor_hz": mine.to_dict(),
            "band_ratio": ratio,
            "rate_hz": config.fs,
            "torque_scale": None if self.adapter_.torque_scale is None else self.adapter_.torque_scale.tolist(),
            "band_shift_max": float(np.max(np.abs(self.adapter_.band_shift))),
            "healthy_gate": self.novelty_.summary() if self.healthy_gate_ else None,
            "damaged_windows": [float(np.mean(p >= 0.5)) if p.size else 0.0 for p in p_damage],
        }
        return self

    def _calibrate_trim(self, flights: Sequence[Flight], names: Sequence[str]) -> Cascade:
        """A model without a healthy profile (format 8 and older): the trim history's zero only."""
        if not self.uses_trim_history:
            raise InvalidValueError(
                "this model holds no healthy profile (written by propwatch 0.8 or older, or trained without healthy "
                "flights) and no trim history: retrain it with this propwatch to carry it to another vehicle"
            )
        means = []
        for name, flight in zip(names, flights, strict=True):
            self.check_flight(flight, name)
            features = self.feature_config.flight_features(flight)[1]
            means.append(self.feature_config.torque_stats(features)[:, :, 0])
        trim = np.concatenate(means)
        self.summary_["calibration"] = {
            "flights": len(flights),
            "windows": int(trim.shape[0]),
            "trained_healthy_trim": self.summary_.get("calibration", {}).get("trained_healthy_trim", self.healthy_trim_.tolist()),
            "healthy_trim": trim.mean(axis=0).tolist(),
        }
        self.healthy_trim_ = trim.mean(axis=0)
        return self

    def _fit_family(self, inputs: StageInputs, family: np.ndarray) -> tuple[LinearProb | None, int | None]:
        """The family stage on the damaged windows and how many balanced samples it took; (None,
        None) without one in the design, or with fewer than two damage families in the data."""
        damaged = np.flatnonzero(family > 0)
        if not self.design.family_inputs or np.unique(family[damaged]).size < 2:
            return None, None
        x, fam = kmeans_balance(inputs.stack(self.design.family_inputs, damaged), family[damaged], self.max_per_class, self.seed)
        return fit_linear_svm(x, fam, self.seed, self.design.svm_c), int(x.shape[0])

    def _fit_rotor(self, x: np.ndarray, rotor: np.ndarray) -> tuple[LinearProb | int, dict[str, Any]]:
        rotors = np.unique(rotor)
        if rotors.size == 1:
            log.warning("damage seen on rotor %d only: the rotor stage always answers it", int(rotors[0]))
            return int(rotors[0]), {"rotors": [int(rotors[0])], "samples": int(x.shape[0])}
        xb, rb = kmeans_balance(x, rotor, self.max_per_class, self.seed)
        return fit_linear_svm(xb, rb, self.seed, self.design.svm_c), {"rotors": rotors.tolist(), "samples": int(xb.shape[0])}

    def history(self) -> FlightHistory:
        """A fresh history for one flight's windows (its trim history, its novelty score's and its
        averaged blocks'): give it to every ``predict_features``/``predict_windows`` call on that
        flight, in order."""
        return FlightHistory(
            RunningMean(self.trim_windows) if self.uses_trim_history else None,
            RunningMean(self.novelty_.history, 1) if self.novelty_ is not None else None,
            self._averaged_mean() if self.averaged_blocks else None,
        )

    @property
    def averaged_blocks(self) -> tuple[str, ...]:
        """The blocks of ``AVERAGED`` whose running means (``<name>_history``) a stage takes."""
        used = {n for s in STAGES for n in self.design.inputs(s)}
        return tuple(b for b in AVERAGED if f"{b}_history" in used)

    def _averaged_mean(self) -> RunningMean:
        width = len(column_names(self.averaged_blocks, self.feature_config))
        return RunningMean(self.trim_windows, width)

    def _averaged(self, inputs: StageInputs, history: FlightHistory | None, runs: np.ndarray | None) -> dict[str, np.ndarray]:
        """The running means over the trim history's windows of the averaged blocks of
        consecutive windows' ``inputs``: carried by ``history`` (fresh if None), or per run of
        ``runs`` (a dataset's flights and copies); empty when no stage takes one."""
        blocks = self.averaged_blocks
        if not blocks:
            return {}
        rows = inputs.stack(blocks)
        if runs is not None:
            mean = run_means(rows, runs, self.trim_windows)
        else:
            h = history.averaged if history is not None and history.averaged is not None else self._averaged_mean()
            mean = h.update(rows)
        edges = np.cumsum([0] + [inputs[b].shape[1] for b in blocks])  # not column_names: it builds every name
        return {b: mean[:, edges[i] : edges[i + 1]] for i, b in enumerate(blocks)}

    def _healthy_trim(self, ds: Dataset) -> np.ndarray:
        """(3,) mean torque command over the healthy windows; zeros without torque or healthy windows."""
        stats = self.feature_config.torque_stats(ds.features)
        healthy = ds.family == FAMILIES.index("none")
        if stats is None or not healthy.any():
            if self.uses_trim_history:
                log.warning("no healthy training flights: the trim history is measured from zero; calibrate on a healthy flight")
            return np.zeros(3)
        return stats[healthy, :, 0].mean(axis=0)

    def dataset_trim(self, ds: Dataset) -> np.ndarray | None:
        """(W, 3) trim deviations (see ``_trim``) of a dataset, each flight and augmented copy
        on its own, or None when the model uses no trim history."""
        if not self.uses_trim_history:
            return None
        return run_means(self.feature_config.torque_stats(ds.features)[:, :, 0], ds.runs, self.trim_windows) - self.healthy_trim_

    def _trim(self, features: np.ndarray, history: FlightHistory | None) -> np.ndarray | None:
        """(W, 3) running mean torque command (roll, pitch, yaw) of consecutive windows of one
        flight, less the healthy trim; ``history`` carries the earlier windows (a fresh one if None)."""
        if not self.uses_trim_history:
            return None
        trim = RunningMean(self.trim_windows) if history is None or history.trim is None else history.trim
        return trim.update(self.feature_config.torque_stats(features)[:, :, 0]) - self.healthy_trim_

    def _fit_estimator(
        self, name: str, ds: Dataset, x: np.ndarray, on_epoch: Callable[[float], None] | None = None
    ) -> tuple[MLPAverage, dict[str, Any]] | None:
        cols = [ds.cut_sum, ds.cut_diff][: len(ESTIMATES[name])]
        y = np.column_stack(cols)
        ok = np.all(np.isfinite(y), axis=1)
        if not ok.any():
            log.warning("no %s windows with cut sizes in mm: no size estimate for that family", name)
            return None
        x, y = x[ok], y[ok]
        # At most max_per_cut windows of each distinct cut, drawn at random (not centroids:
        # averaged windows are less noisy than the windows the estimator sees in flight).
        key = np.unique(y, axis=0, return_inverse=True)[1].ravel()
        rng = np.random.default_rng(self.seed)
        idx = np.concatenate([rng.permutation(np.flatnonzero(key == k))[: self.max_per_cut] for k in np.unique(key)])
        seeds = tuple(self.seed + k for k in range(self.design.mlp_members))
        trained = train_mlps(
            x[idx], y[idx], seeds, self.hidden, self.epochs, val_fraction=self.val_fraction, batch_size=128,
            on_epoch=on_epoch,
        )
        members, infos = zip(*trained)
        info = dict(infos[0])  # the first member's, plus every member's validation MSE
        info["members"] = len(members)
        info["val_mse_members_mm2"] = [i["val_mse_mm2"] for i in infos]
        info["outputs"] = list(ESTIMATES[name])
        info["sum_max_mm"] = float(y[:, 0].max())  # estimates above it are extrapolations
        return MLPAverage(tuple(members)), info

    @property
    def trained_max_sum_mm(self) -> dict[str, float]:
        """Per damage family with a size estimate, the largest cut sum among its training labels."""
        est = self.summary_.get("estimators", {}) if self.fitted else {}
        return {name: float(info["sum_max_mm"]) for name, info in est.items() if "sum_max_mm" in info}

    # ---- compatibility ----------------------------------------------------------------------
    def check_flight(self, flight: Flight, name: str | None = None, config: FeatureConfig | None = None) -> np.ndarray:
        """:meth:`check_streams` for a Flight."""
        return self.check_streams(
            flight.vehicle, {k: s.nominal_rate_hz for k, s in flight.streams().items()},
            name or flight.source.path or "(in memory)", flight.absent_channels, config,
        )

    def check_streams(
        self, vehicle: Vehicle, rates_hz: Mapping[str, float], name: str, absent: Sequence[str] = (),
        config: FeatureConfig | None = None,
    ) -> np.ndarray:
        """The model's rotors in ``vehicle``'s numbering (see :func:`~propwatch.vehicle.rotor_map`),
        after checking that a flight of ``vehicle`` with these streams (name -> rate in Hz) can
        feed the model (``absent``: channels the log lacks), or ``config`` where given (the one a
        calibration is about to set): IncompatibleFlightError naming what does not fit."""
        self._check_fitted()
        (config or self.feature_config).check_streams(rates_hz, name, absent)
        return self._rotor_perm(vehicle, name)

    def _rotor_perm(self, vehicle: Vehicle, name: str) -> np.ndarray:
        perm = rotor_map(self.vehicle, vehicle)
        if perm is not None:
            return perm
        if vehicle.n_rotors != self.vehicle.n_rotors:
            raise IncompatibleFlightError(
                f"the model is for a {self.vehicle.n_rotors}-rotor vehicle ({self.vehicle.name!r}); "
                f"flight {name} has {vehicle.n_rotors} rotors ({vehicle.name!r})"
            )
        raise IncompatibleFlightError(
            f"the model's vehicle {self.vehicle.name!r} does not match flight {name}'s vehicle "
            f"{vehicle.name!r} (rotor positions or spin directions differ); use a model trained for this vehicle"
        )

    # ---- prediction ---------------------------------------------------------------------------
    def estimate(self, family: str, features: np.ndarray, trim: np.ndarray | None = None) -> np.ndarray:
        """Size estimates (W, outputs) in mm, at least 0, of a family's estimator on (W, F) features
        and, with the trim history, their (W, 3) ``trim`` (``Predictions.trim``, ``dataset_trim``)."""
        if self.uses_trim_history and trim is None:
            raise InvalidValueError("this model's size stage needs the windows' trim history: pass trim")
        inputs = StageInputs(self.feature_config, np.asarray(features, dtype=np.float64), trim)
        return self._estimate(family, inputs.stack(self.design.size_inputs))

    def _estimate(self, family: str, inputs: np.ndarray) -> np.ndarray:
        return np.maximum(self.estimators_[family].predict(inputs), 0.0)

    def _check_fitted(self) -> None:
        if not self.fitted:
            raise ModelError("this cascade is not fitted: call fit(flights) or load a model file")

    def predict(self, flight: Flight) -> Predictions:
        """Predictions for every window of a flight, rotors in its vehicle's numbering."""
        perm = self.check_flight(flight)
        t_end, features = self.feature_config.flight_features(flight)
        f = self._checked_features(features)
        with single_thread():
            return self._predict(f, t_end, self._trim(f, None), perm, None)

    def predict_windows(
        self,
        windows: np.ndarray,
        t_end: np.ndarray | None = None,
        history: FlightHistory | None = None,
        vehicle: Vehicle | None = None,
    ) -> Predictions:
        """Predictions for (W, window, C) windows in the model's channel order; ``history`` and
        ``vehicle`` as in ``predict_features``."""
        self._check_fitted()
        features = self.feature_config.extract(windows)
        t = np.arange(features.shape[0], dtype=float) if t_end is None else np.asarray(t_end, dtype=float)
        return self.predict_features(features, t, history, vehicle)

    def predict_features(
        self,
        features: np.ndarray,
        t_end: np.ndarray,
        history: FlightHistory | None = None,
        vehicle: Vehicle | None = None,
    ) -> Predictions:
        """Predictions for precomputed (W, F) features of consecutive windows of one flight, in
        order. A model averages the windows' torque commands (a trim history) and novelty scores
        over recent windows: ``history`` (from ``history()``) carries them from one call to the
        next on the same flight (a replay's one window at a time); without it the windows are a
        flight of their own.
        Rotors are numbered as ``vehicle``'s (default: the model's)."""
        self._check_fitted()
        perm = None if vehicle is None else self._rotor_perm(vehicle, "(windows)")
        f = self._checked_features(features)
        with single_thread():
            return self._predict(f, t_end, self._trim(f, history), perm, history)

    def predict_dataset(self, ds: Dataset) -> Predictions:
        """Predictions for every window of a dataset (each flight and copy with its own trim and
        novelty histories), rotors in the model's numbering."""
        self._check_fitted()
        f = self._checked_features(ds.features)
        with single_thread():
            return self._predict(f, ds.t_end, self.dataset_trim(ds), None, None, ds.runs)

    def _checked_features(self, features: np.ndarray) -> np.ndarray:
        """The features as float64, mapped onto the training vehicle's levels by a calibrated model."""
        f = np.asarray(features, dtype=np.float64)
        if f.ndim != 2 or f.shape[1] != self.feature_config.n_features:
            raise ModelError(f"features of shape {f.shape} do not fit the model ({self.feature_config.n_features} per window)")
        return f if self.adapter_ is None else self.adapter_.apply(self.feature_config, f)

    def _novelty_ratio(self, x: np.ndarray, history: FlightHistory | None, runs: np.ndarray | None) -> np.ndarray:
        """(W,) novelty ratios of consecutive windows' inputs: the score's running mean (in log)
        over the stage's history, carried by ``history`` (fresh if None), or per run of ``runs``."""
        log_score = self.novelty_.log_score(x)
        if runs is None:
            h = history.novelty if history is not None and history.novelty is not None else RunningMean(self.novelty_.history, 1)
            return self.novelty_.ratio(h.update(log_score).ravel())
        return self.novelty_.ratio(run_means(log_score.reshape(-1, 1), runs, self.novelty_.history).ravel())

    def _novelty(
        self, inputs: StageInputs, history: FlightHistory | None, runs: np.ndarray | None
    ) -> tuple[np.ndarray | None, tuple[str, ...] | None]:
        """(W,) novelty ratios and, for the windows above 1, where each moved most; (None, None)
        without a novelty stage."""
        if self.novelty_ is None:
            return None, None
        x = inputs.stack(self.novelty_.blocks)
        ratio = self._novelty_ratio(x, history, runs)
        return ratio, self._changes(x, ratio > 1.0)

    def _changes(self, x: np.ndarray, mark: np.ndarray) -> tuple[str, ...]:
        """Per window of novelty inputs ``x``, where it moved most for the windows ``mark`` marks,
        "" for the others."""
        change = [""] * x.shape[0]
        if mark.any():
            names = self.novelty_names
            col, z = self.novelty_.change(x[mark], self.feature_config.n_bands, len(self.feature_config.channels))
            for i, c, v in zip(np.flatnonzero(mark), col, z, strict=True):
                change[i] = describe_change(names, int(c), float(v))
        return tuple(change)

    @property
    def novelty_names(self) -> tuple[str, ...]:
        """The novelty stage's column names."""
        return column_names(self.novelty_.blocks, self.feature_config) if self.novelty_ is not None else ()

    def _predict_detection(
        self, f: np.ndarray, t_end: np.ndarray, trim: np.ndarray | None, history: FlightHistory | None, runs: np.ndarray | None
    ) -> Predictions:
        n = f.shape[0]
        x = StageInputs(self.feature_config, f, trim).stack(self.novelty_.blocks)
        ratio = self._novelty_ratio(x, history, runs)
        p = self.novelty_.p_novel(ratio)
        cut = np.where(p < 0.5, 0.0, np.nan)
        return Predictions(t_end, np.column_stack([1.0 - p, p]), cut, cut.copy(), np.zeros((n, 0)), f, trim,
                           classes=DETECTION, novelty=ratio, change=self._changes(x, p >= 0.5))

    def _predict(
        self, f: np.ndarray, t_end: np.ndarray, trim: np.ndarray | None, perm: np.ndarray | None,
        history: FlightHistory | None, runs: np.ndarray | None = None,
    ) -> Predictions:
        """``history`` carries a flight's earlier windows; ``runs`` (a dataset's) marks which rows
        are one flight's (or augmented copy's) consecutive windows instead."""
        if self.detection_only:
            return self._predict_detection(f, t_end, trim, history, runs)
        n = f.shape[0]
        inputs = StageInputs(self.feature_config, f, trim)  # each block computed once for every stage
        inputs.averaged = self._averaged(inputs, history, runs)
        probs = np.zeros((n, len(FAMILIES)))
        if n:
            p = self.type_model_.predict_proba(inputs.stack(self.design.type_inputs))
            for j, c in enumerate(self.type_model_.classes):
                probs[:, int(c)] = p[:, j]
            if self.family_model_ is not None:
                q = self.family_model_.predict_proba(inputs.stack(self.design.family_inputs))
                damaged = 1.0 - probs[:, 0]
                for j, c in enumerate(self.family_model_.classes):
                    probs[:, int(c)] = damaged * q[:, j]
        ratio, change = self._novelty(inputs, history, runs)
        if self.healthy_gate_ and ratio is not None:
            probs = _gated(probs, self.novelty_.p_novel(ratio))
        best = np.argmax(probs, axis=1)
        cut_sum = np.full(n, np.nan)
        cut_diff = np.full(n, np.nan)
        healthy = best == 0
        cut_sum[healthy] = 0.0
        cut_diff[healthy] = 0.0
        rotor_probs = np.zeros((n, self.vehicle.n_rotors))
        rotor_x = inputs.stack(self.design.rotor_inputs) if n else None
        for name, model in self.rotor_models_.items():
            fi = FAMILIES.index(name)
            if isinstance(model, int):
                rotor_probs[:, model - 1] += probs[:, fi]
            elif n:
                pr = model.predict_proba(rotor_x)
                for j, r in enumerate(model.classes):
                    rotor_probs[:, int(r) - 1] += probs[:, fi] * pr[:, j]
            sel = np.flatnonzero(best == fi)
            if name in self.estimators_ and sel.size:
                est = self._estimate(name, inputs.stack(self.design.size_inputs, sel))
                cut_sum[sel] = est[:, 0]
                if est.shape[1] > 1:
                    cut_diff[sel] = np.minimum(est[:, 1], est[:, 0])
        if perm is not None:  # the model's rotor k + 1 is the flight's rotor perm[k] + 1
            renumbered = np.empty_like(rotor_probs)
            renumbered[:, perm] = rotor_probs
            rotor_probs = renumbered
        unfamiliar = None if ratio is None or self.healthy_gate_ else ratio > 1.0
        return Predictions(t_end, probs, cut_sum, cut_diff, rotor_probs, f, trim, novelty=ratio, unfamiliar=unfamiliar, change=change)


def _gated(probs: np.ndarray, p_damage: np.ndarray) -> np.ndarray:
    """(W, families) type probabilities with P(damage) ``p_damage`` (W,) from the healthy gate,
    shared among the damaged families as the type stage shares its own (evenly where it gives
    them nothing)."""
    damaged = probs[:, 1:]
    total = damaged.sum(axis=1, keepdims=True)
    share = np.where(total > 0, damaged / np.maximum(total, 1e-300), 1.0 / damaged.shape[1])
    return np.column_stack([1.0 - p_damage, p_damage[:, None] * share])
