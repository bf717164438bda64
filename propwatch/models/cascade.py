"""The detection cascade: damage type, then per family the cut size and the damaged rotor.

Stage 1, a linear SVM with probabilities, classifies each window as ``none``, ``sym_asym`` or
``longitudinal`` (FAMILIES). For each damage family the data supports, MLPs estimate the
cut (sum and |difference| of the tip cuts for ``sym_asym``, the sum for ``longitudinal``)
and a linear SVM locates the rotor; with the feature config's cross block
(``FeatureConfig(cross=True)``) the rotor stage alone also gets the in-band correlations.
Classes are balanced by K-means centroids, as in the paper.
With ``abs_trim`` (the default; not in the paper) the type and size stages also get the size
of the roll and pitch torque commands' window means, the controller's trim: a cut rotor makes
less thrust (symmetric, asymmetric) or more (longitudinal), and the controller holds the
vehicle level with a steady roll/pitch command whose signs say which rotor and whose size says
how much. The signs are the rotor stage's business (it keeps the signed means); a linear type
stage cannot use them, because healthy windows lie between the four rotors' clusters, but it
can use the size. On the simulated paper campaign (simulator version 5, trained on seed 0,
120 s flights) this raised damage type on cuts >= 10 mm from 93.58 to 95.30 % (test seed 1)
and 90.90 to 92.99 % (seed 2), and lowered the cut-sum MAE from 3.41 to 3.25 mm and 3.43 to
3.23 mm. Not the yaw command: in a real flight it is mostly the pilot's (the real F450 ULog's
yaw mean is 0.08, four times any simulated damage's); with |yaw mean| too the simulated numbers
were the same (95.28 / 92.94 %, 3.25 / 3.26 mm) and a seed-0 cascade's mean cut sum for that
log 18.4 mm instead of 17.0 mm (truth 15 mm).
With ``trim_windows`` (default 50; not in the paper) the stages also get the trim history
(:mod:`propwatch.models.trim`): each window's torque commands averaged over the flight's last
50 windows (7.2 s of strides), less the mean command of the healthy training windows. The type
and size stages get its size on each axis (the type stage its log too), the rotor stage its
signs. One window's mean command is mostly the pilot's and the gusts'; averaged over 50, a
10 mm symmetric cut's trim stands out. Simulated paper campaign, trained on seed 0, test seeds
1 / 2: type on cuts >= 10 mm 96.36 / 94.34 -> 97.00 / 97.38 %, rotor (cross block) 95.21 /
94.23 -> 95.58 / 95.15 %, cut-sum MAE 2.91 / 2.91 -> 2.04 / 1.98 mm. Longer averages type
damage better but call more healthy windows damaged (type stage alone, cuts >= 10 mm / healthy
windows right, seed 2; the campaign has one healthy flight): 10 windows 95.41 / 52.0 %, 30
96.94 / 43.3 %, 50 97.38 / 40.6 %, 100 97.79 / 33.5 %, 200 97.83 / 20.8 %, none 94.34 / 53.2 %;
with 12 more healthy training flights 50 windows gave 96.46 / 98.3 % against 92.70 / 97.8 %
without the history. Predictions take consecutive windows of one flight in order (see
``predict_features``).
The size stage (not in the paper either) takes the band energies as log(energy + 0.001), and
averages ``mlp_members`` (default 3) of the paper's MLPs, each trained alike on seed + k: the
MAE is mostly window noise plus MLP training-seed spread (single MLPs of seeds 0 / 1 / 2 gave
3.25 / 3.26 / 3.34 mm on test seed 1). With the trim inputs, test seeds 1 / 2: log energies
alone 3.08 / 3.11 mm (mean over three training seeds 3.15 against 3.27 mm), three members alone
3.05 mm (seed 1), both 2.90 / 2.87 mm. The members train together as one batched network
(:func:`~propwatch.models.mlp.train_mlps`), in less time than one MLP alone took before.
With ``log_classifiers`` (the default; not in the paper) the type SVM also gets logarithms of
its inputs and the rotor SVM log band energies (see ``_type_inputs``, ``_rotor_inputs``).
``Cascade(abs_trim=False, log_energies=False, mlp_members=1, log_classifiers=False)`` is the
paper's cascade.
A family without training data is recorded as missing and always gets probability 0.
The classifiers' classes are balanced as the paper does: every class larger than the smallest
becomes that many K-means centroids (the smallest keeps its windows; ``max_per_class`` bounds
the count for speed, and a cap below the smallest class turns every class into centroids,
which are smoother than real windows and cost accuracy);
the estimators train on at most ``max_per_cut`` random windows of each distinct cut (the
default 4000 keeps every window of a 120 s paper campaign flown on four rotors: on the
simulated campaign (simulator version 3), 1500 windows a cut gave a sym/asym cut-sum MAE of
4.1 mm over all windows of a new seed, 3000 gave 3.4 mm; the MLP is still improving at
epoch 200, so more distinct windows, not more epochs, is what helps within the paper's 200).

Per window, the estimates follow the most probable family: ``none`` gives 0 mm; a family
without a size estimate (no mm labels, or longitudinal's difference) gives NaN.
``rotor_probs[:, k]`` is the probability that rotor k+1 is damaged: the sum over damage
families of P(family) * P(rotor | family); it sums to P(damaged).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from propwatch.errors import InvalidValueError, ModelError
from propwatch.flight import Flight
from propwatch.labels import FAMILIES
from propwatch.models.augment import AUGMENTS
from propwatch.models.blas import single_thread
from propwatch.models.balance import kmeans_balance
from propwatch.models.dataset import Dataset, Progress, build_dataset, check_vehicles, flight_name
from propwatch.models.features import FeatureConfig
from propwatch.models.linear import LinearProb, fit_linear_svm
from propwatch.models.mlp import MLPAverage, train_mlps
from propwatch.models.trim import TrimHistory
from propwatch.vehicle import Vehicle

log = logging.getLogger(__name__)

#: Added to the normalised band energies (at most 1) before the size stage's log.
_LOG_EPS = 1e-3

#: Estimator outputs per damage family.
ESTIMATES: dict[str, tuple[str, ...]] = {"sym_asym": ("sum", "diff"), "longitudinal": ("sum",)}


@dataclass(frozen=True)
class Predictions:
    """Per-window cascade output; ``type_probs`` columns follow FAMILIES."""

    t_end: np.ndarray  # (W,) seconds, time of each window's last sample
    type_probs: np.ndarray  # (W, 3)
    cut_sum_mm: np.ndarray  # (W,)
    cut_diff_mm: np.ndarray  # (W,) NaN where the family has no estimate
    rotor_probs: np.ndarray  # (W, n_rotors)
    features: np.ndarray  # (W, F)
    trim: np.ndarray | None = None  # (W, 3) trim history less the healthy trim; None without one

    def __len__(self) -> int:
        return int(self.t_end.shape[0])

    @property
    def family(self) -> np.ndarray:
        """(W,) index into FAMILIES of the most probable family."""
        return np.argmax(self.type_probs, axis=1)

    @property
    def rotor(self) -> np.ndarray:
        """(W,) 1-based most probable damaged rotor."""
        return np.argmax(self.rotor_probs, axis=1) + 1


class Cascade:
    """Damage type, size and rotor from flight windows; ``fit`` then ``predict``."""

    def __init__(
        self,
        feature_config: FeatureConfig | None = None,
        augment: str = "symmetry",
        seed: int = 0,
        epochs: int = 200,
        max_per_class: int = 5000,
        max_per_cut: int = 4000,
        val_fraction: float = 0.3,
        hidden: tuple[int, ...] = (32, 8, 4),
        abs_trim: bool = True,
        log_energies: bool = True,
        mlp_members: int = 3,
        log_classifiers: bool = True,
        trim_windows: int = 50,
    ) -> None:
        self.feature_config = feature_config or FeatureConfig()
        self.augment = augment
        self.seed = seed
        self.epochs = epochs
        self.max_per_class = max_per_class
        self.max_per_cut = max_per_cut
        self.val_fraction = val_fraction
        self.hidden = tuple(hidden)
        self.abs_trim = bool(abs_trim)
        self.log_energies = bool(log_energies)
        self.mlp_members = int(mlp_members)
        self.log_classifiers = bool(log_classifiers)
        self.trim_windows = int(trim_windows)
        if self.trim_windows < 0:
            raise InvalidValueError(f"trim_windows must be 0 (off) or more, got {trim_windows}")
        if self.mlp_members < 1:
            raise InvalidValueError(f"mlp_members must be at least 1, got {mlp_members}")
        if augment not in AUGMENTS:
            raise InvalidValueError(f"unknown augmentation {augment!r}: use one of {', '.join(AUGMENTS)}")

    # ---- fitted state -------------------------------------------------------------------------
    vehicle: Vehicle
    families: tuple[str, ...]  # families the type classifier was trained on
    type_model_: LinearProb
    estimators_: dict[str, MLPAverage]
    rotor_models_: dict[str, LinearProb | int]  # an int: the one rotor seen for that family
    healthy_trim_: np.ndarray  # (3,) mean torque command of the healthy training windows
    summary_: dict[str, Any]

    @property
    def fitted(self) -> bool:
        return hasattr(self, "type_model_")

    @property
    def missing_families(self) -> tuple[str, ...]:
        self._check_fitted()
        return tuple(f for f in FAMILIES if f not in self.families)

    def params(self) -> dict[str, Any]:
        return {
            "augment": self.augment,
            "seed": self.seed,
            "epochs": self.epochs,
            "max_per_class": self.max_per_class,
            "max_per_cut": self.max_per_cut,
            "val_fraction": self.val_fraction,
            "hidden": list(self.hidden),
            "abs_trim": self.abs_trim,
            "log_energies": self.log_energies,
            "mlp_members": self.mlp_members,
            "log_classifiers": self.log_classifiers,
            "trim_windows": self.trim_windows,
        }

    @classmethod
    def from_params(cls, feature_config: FeatureConfig, params: dict[str, Any]) -> Cascade:
        """An unfitted cascade with ``params()``'s settings; model files written before these
        options existed have the paper's stage inputs and one MLP a family (format 2 and 3) and
        plain classifier inputs (2 to 4), no trim history (2 to 5)."""
        return cls(
            feature_config,
            augment=params["augment"],
            seed=int(params["seed"]),
            epochs=int(params["epochs"]),
            max_per_class=int(params["max_per_class"]),
            max_per_cut=int(params["max_per_cut"]),
            val_fraction=float(params["val_fraction"]),
            hidden=tuple(params["hidden"]),
            abs_trim=bool(params.get("abs_trim", False)),
            log_energies=bool(params.get("log_energies", False)),
            mlp_members=int(params.get("mlp_members", 1)),
            log_classifiers=bool(params.get("log_classifiers", False)),
            trim_windows=int(params.get("trim_windows", 0)),
        )

    # ---- training ---------------------------------------------------------------------------
    def fit(self, flights: Sequence[Flight], progress: Progress | None = None) -> Cascade:
        """Build the dataset (features, augmentation) from labelled flights and fit every stage."""
        vehicle = check_vehicles(flights)
        ds = build_dataset(flights, self.feature_config, self.augment, progress)
        return self.fit_dataset(ds, vehicle)

    def fit_dataset(self, ds: Dataset, vehicle: Vehicle) -> Cascade:
        """Fit every stage the data supports on a built dataset."""
        if ds.features.shape[1] != self.feature_config.n_features:
            raise InvalidValueError("dataset features do not match this cascade's feature config")
        present = ds.families_present
        if len(present) < 2:
            only = present[0] if present else "no"
            raise InvalidValueError(
                f"training data has only {only!r} windows ({len(ds.flight_names)} flights); the damage-type "
                f"classifier needs at least two of {', '.join(FAMILIES)}"
            )
        self.healthy_trim_ = self._healthy_trim(ds)
        trim = self.dataset_trim(ds)
        x, fam = kmeans_balance(self._type_inputs(ds.features, trim=trim), ds.family, self.max_per_class, self.seed)
        type_model = fit_linear_svm(x, fam, self.seed, self._svm_c)
        summary: dict[str, Any] = {
            "windows": len(ds),
            "flights": len(ds.flight_names),
            "type_samples": int(x.shape[0]),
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
            sel = ds.family == FAMILIES.index(name)
            part = None if trim is None else trim[sel]
            rotor_models[name], summary["rotor"][name] = self._fit_rotor(
                self._rotor_inputs(ds.features[sel], trim=part), ds.rotor[sel]
            )
            mlp = self._fit_estimator(name, ds.subset(sel), part)
            if mlp is not None:
                estimators[name], summary["estimators"][name] = mlp
        self.vehicle = vehicle
        self.families = tuple(FAMILIES[int(c)] for c in type_model.classes)
        self.type_model_ = type_model
        self.estimators_ = estimators
        self.rotor_models_ = rotor_models
        self.summary_ = summary
        return self

    def calibrate(self, flights: Sequence[Flight]) -> Cascade:
        """Take the healthy trim from healthy flights of the vehicle the model will watch.

        The trim history is measured against the healthy trim of the training flights' vehicle.
        Another airframe of the same type has its own (centre of mass, motor tilt and tolerances;
        on the simulated F450 a new airframe's healthy trim is as far from the trained one as a
        10 mm symmetric cut's), so before the model watches it, fly it with good propellers and
        calibrate on that flight. Flights labelled damaged are refused; unlabelled ones are taken
        as healthy. Returns self, with the change recorded in ``summary_["calibration"]``.
        """
        self._check_fitted()
        if not self.uses_trim_history:
            raise InvalidValueError("this model has no trim history (trained with trim_windows 0 or without torque): nothing to calibrate")
        if not flights:
            raise InvalidValueError("calibration needs at least one healthy flight")
        means = []
        for i, flight in enumerate(flights):
            name = flight_name(flight, i)
            if flight.label is not None and flight.label.damaged:
                raise InvalidValueError(f"flight {name} is labelled {flight.label}; calibrate on flights with healthy propellers")
            if flight.vehicle.n_rotors != self.vehicle.n_rotors:
                raise ModelError(
                    f"flight {name} is of a {flight.vehicle.n_rotors}-rotor vehicle; the model is for "
                    f"{self.vehicle.name!r} ({self.vehicle.n_rotors} rotors)"
                )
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

    def _fit_rotor(self, x: np.ndarray, rotor: np.ndarray) -> tuple[LinearProb | int, dict[str, Any]]:
        rotors = np.unique(rotor)
        if rotors.size == 1:
            log.warning("damage seen on rotor %d only: the rotor stage always answers it", int(rotors[0]))
            return int(rotors[0]), {"rotors": [int(rotors[0])], "samples": int(x.shape[0])}
        xb, rb = kmeans_balance(x, rotor, self.max_per_class, self.seed)
        return fit_linear_svm(xb, rb, self.seed, self._svm_c), {"rotors": rotors.tolist(), "samples": int(xb.shape[0])}

    @property
    def uses_trim_history(self) -> bool:
        """Whether the stages get the trim history (``trim_windows`` > 0 and torque among the signals)."""
        return self.trim_windows > 0 and self.feature_config.has_torque

    def trim_history(self) -> TrimHistory | None:
        """A fresh trim history for one flight's windows (None when the model uses none): give it
        to every ``predict_features``/``predict_windows`` call on that flight, in order."""
        return TrimHistory(self.trim_windows) if self.uses_trim_history else None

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
        out = np.empty((len(ds), 3))
        runs = ds.flight * (int(ds.copy.max(initial=0)) + 1) + ds.copy
        for r in np.unique(runs):
            rows = np.flatnonzero(runs == r)  # one run's windows, in order
            out[rows] = self._trim(ds.features[rows], self.trim_history())
        return out

    def _trim(self, features: np.ndarray, history: TrimHistory | None) -> np.ndarray | None:
        """(W, 3) running mean torque command (roll, pitch, yaw) of consecutive windows of one
        flight, less the healthy trim; ``history`` carries the earlier windows (a fresh one if None)."""
        if not self.uses_trim_history:
            return None
        history = self.trim_history() if history is None else history
        return history.update(self.feature_config.torque_stats(features)[:, :, 0]) - self.healthy_trim_

    def _fit_estimator(self, name: str, ds: Dataset, trim: np.ndarray | None) -> tuple[MLPAverage, dict[str, Any]] | None:
        cols = [ds.cut_sum, ds.cut_diff][: len(ESTIMATES[name])]
        y = np.column_stack(cols)
        ok = np.all(np.isfinite(y), axis=1)
        if not ok.any():
            log.warning("no %s windows with cut sizes in mm: no size estimate for that family", name)
            return None
        x, y = self._estimator_inputs(ds.features[ok], trim=None if trim is None else trim[ok]), y[ok]
        # At most max_per_cut windows of each distinct cut, drawn at random. Not K-means
        # centroids: averaged windows are less noisy than the windows the estimator sees in
        # flight, and training on them raised the simulated cut-sum MAE from 2.7 to 3.6 mm.
        key = np.unique(y, axis=0, return_inverse=True)[1].ravel()
        rng = np.random.default_rng(self.seed)
        idx = np.concatenate([rng.permutation(np.flatnonzero(key == k))[: self.max_per_cut] for k in np.unique(key)])
        seeds = tuple(self.seed + k for k in range(self.mlp_members))
        trained = train_mlps(
            x[idx], y[idx], seeds, self.hidden, self.epochs, val_fraction=self.val_fraction, batch_size=128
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

    @property
    def n_size_inputs(self) -> int:
        """How many inputs the size stage takes (see ``_estimator_inputs``)."""
        return self._estimator_inputs(self._no_windows, trim=self._no_trim).shape[1]

    def _stage_inputs(self, features: np.ndarray) -> np.ndarray:
        """What the type and size stages get: every feature but the cross block, which only the
        rotor stage gets (with it, the type stage and the estimators did worse on the
        simulated campaign: type 89.5 vs 90.7 %, cut-sum MAE 4.25 vs 3.71 mm), then with
        ``abs_trim`` and torque signals |window mean| of the roll and of the pitch torque command."""
        cols = self.feature_config.paper_columns
        x = features if cols is None else features[:, cols]
        stats = self.feature_config.torque_stats(features) if self.abs_trim else None
        return x if stats is None else np.column_stack([x, np.abs(stats[:, :2, 0])])

    @property
    def n_type_inputs(self) -> int:
        """How many inputs the type stage takes (see ``_type_inputs``)."""
        return self._type_inputs(self._no_windows, trim=self._no_trim).shape[1]

    @property
    def n_rotor_inputs(self) -> int:
        """How many inputs the rotor stage takes (see ``_rotor_inputs``)."""
        return self._rotor_inputs(self._no_windows, trim=self._no_trim).shape[1]

    @property
    def _no_windows(self) -> np.ndarray:
        """(0, n_features) features: the input builders on it give their widths."""
        return np.empty((0, self.feature_config.n_features))

    @property
    def _no_trim(self) -> np.ndarray | None:
        """``_trim`` of ``_no_windows``."""
        return np.empty((0, 3)) if self.uses_trim_history else None

    @property
    def _svm_c(self) -> float:
        """The type and rotor SVMs' C: 0.03 on the log inputs (simulated type on cuts >= 10 mm
        96.36 / 94.37 % on test seeds 1 / 2, against 96.24 / 94.29 % at 0.1), the paper's 0.1 else."""
        return 0.03 if self.log_classifiers else 0.1

    def _type_inputs(
        self, features: np.ndarray, logged: np.ndarray | None = None, trim: np.ndarray | None = None
    ) -> np.ndarray:
        """The type stage's inputs: ``_stage_inputs``, with ``log_classifiers`` after their logs:
        log(band energy + 0.001), log(m + 1e-12) of each torque command's variance and fourth
        moment, and log(|trim| + 0.001). A linear stage gets a cheap nonlinearity: on the
        simulated paper campaign (seed 0, 120 s flights; test seeds 1 / 2) the type on cuts >=
        10 mm went from 95.30 / 92.99 % to 95.40 / 93.77 % with log energies instead of the raw
        ones, 95.82 / 94.02 % with both, 96.22 / 94.18 % with the moments' logs too, 96.36 /
        94.37 % with the trims' and C = 0.03. ``logged``, if given, is ``_with_log_bands(features)``
        (prediction computes it once for every stage). With the trim history, the size of each
        axis's ``trim`` (W, 3) deviation, and with ``log_classifiers`` its log(| | + 0.001) too."""
        x = self._stage_inputs(features)
        size = None if trim is None else np.abs(trim)
        if not self.log_classifiers:
            return x if size is None else np.column_stack([x, size])
        cfg = self.feature_config
        logged = self._with_log_bands(features) if logged is None else logged
        logs = [logged[:, : self._n_band_columns]]
        stats = cfg.torque_stats(features)
        if stats is not None:
            logs.append(np.log(stats[:, :, [1, 3]].reshape(len(x), 6) + 1e-12))
            if self.abs_trim:
                logs.append(np.log(x[:, -2:] + _LOG_EPS))
        extra = [] if size is None else [np.log(size + _LOG_EPS), size]
        return np.concatenate([*logs, x, *extra], axis=1)

    def _rotor_inputs(
        self, features: np.ndarray, logged: np.ndarray | None = None, trim: np.ndarray | None = None
    ) -> np.ndarray:
        """The rotor stage's inputs: every feature (with the cross block), with
        ``log_classifiers`` the band energies as log(energy + 0.001): rotor on the simulated
        campaign 84.02 -> 84.58 % of windows (test seed 1; seed 2 82.96 -> 83.57 %), with the
        cross block 94.81 -> 95.13 % (93.62 -> 93.94 %). Its logs of moments and trims, and a
        rotor stage pooled over the families, did no better. ``logged`` as in ``_type_inputs``;
        with the trim history, the signed ``trim`` (W, 3) deviations last (their signs point
        at the rotor)."""
        x = features
        if self.log_classifiers:
            x = self._with_log_bands(features) if logged is None else logged
        return x if trim is None else np.column_stack([x, trim])

    def _estimator_inputs(
        self, features: np.ndarray, logged: np.ndarray | None = None, trim: np.ndarray | None = None
    ) -> np.ndarray:
        """The size stage's inputs: ``_stage_inputs``, with ``log_energies`` of the features with
        the band energies as log(energy + 0.001) (the trims and moments are the same either way).
        ``logged`` as in ``_type_inputs``; with the trim history, the size of the ``trim`` (W, 3)
        deviations last."""
        if self.log_energies:
            features = self._with_log_bands(features) if logged is None else logged
        x = self._stage_inputs(features)
        return x if trim is None else np.column_stack([x, np.abs(trim)])

    def _with_log_bands(self, features: np.ndarray) -> np.ndarray:
        """(W, F) features with their band energies (the first columns) as log(energy + 0.001)."""
        n = self._n_band_columns
        return np.concatenate([np.log(features[:, :n] + _LOG_EPS), features[:, n:]], axis=1)

    @property
    def _n_band_columns(self) -> int:
        """How many band-energy columns lead the features (and the stage inputs)."""
        return self.feature_config.n_bands * len(self.feature_config.channels)

    # ---- prediction ---------------------------------------------------------------------------
    def estimate(self, family: str, features: np.ndarray, trim: np.ndarray | None = None) -> np.ndarray:
        """Size estimates (W, outputs) in mm, at least 0, of a family's estimator on (W, F) features
        and, with the trim history, their (W, 3) ``trim`` (``Predictions.trim``, ``dataset_trim``)."""
        if self.uses_trim_history and trim is None:
            raise InvalidValueError("this model's size stage needs the windows' trim history: pass trim")
        return self._estimate(family, self._estimator_inputs(features, trim=trim))

    def _estimate(self, family: str, inputs: np.ndarray) -> np.ndarray:
        return np.maximum(self.estimators_[family].predict(inputs), 0.0)

    def _check_fitted(self) -> None:
        if not self.fitted:
            raise ModelError("this cascade is not fitted: call fit(flights) or load a model file")

    def predict(self, flight: Flight) -> Predictions:
        """Predictions for every window of a flight (the flight must have the model's signals)."""
        self._check_fitted()
        if flight.vehicle.n_rotors != self.vehicle.n_rotors:
            raise ModelError(
                f"model is for vehicle {self.vehicle.name!r} ({self.vehicle.n_rotors} rotors); the flight's "
                f"vehicle {flight.vehicle.name!r} has {flight.vehicle.n_rotors}"
            )
        t_end, features = self.feature_config.flight_features(flight)
        return self.predict_features(features, t_end)

    def predict_windows(
        self, windows: np.ndarray, t_end: np.ndarray | None = None, history: TrimHistory | None = None
    ) -> Predictions:
        """Predictions for (W, window, C) windows in the model's channel order; ``history`` as
        in ``predict_features``."""
        self._check_fitted()
        features = self.feature_config.extract(windows)
        t = np.arange(features.shape[0], dtype=float) if t_end is None else np.asarray(t_end, dtype=float)
        return self.predict_features(features, t, history)

    def predict_features(self, features: np.ndarray, t_end: np.ndarray, history: TrimHistory | None = None) -> Predictions:
        """Predictions for precomputed (W, F) features of consecutive windows of one flight, in
        order. A model with a trim history averages the windows' torque commands: ``history``
        (from ``trim_history()``) carries them from one call to the next on the same flight
        (a replay's one window at a time); without it the windows are a flight of their own."""
        self._check_fitted()
        f = self._checked_features(features)
        with single_thread():
            return self._predict(f, t_end, self._trim(f, history))

    def predict_dataset(self, ds: Dataset) -> Predictions:
        """Predictions for every window of a dataset (each flight and copy with its own trim history)."""
        self._check_fitted()
        f = self._checked_features(ds.features)
        with single_thread():
            return self._predict(f, ds.t_end, self.dataset_trim(ds))

    def _checked_features(self, features: np.ndarray) -> np.ndarray:
        f = np.asarray(features, dtype=np.float64)
        if f.ndim != 2 or f.shape[1] != self.feature_config.n_features:
            raise ModelError(f"features of shape {f.shape} do not fit the model ({self.feature_config.n_features} per window)")
        return f

    def _predict(self, f: np.ndarray, t_end: np.ndarray, trim: np.ndarray | None) -> Predictions:
        n = f.shape[0]
        logged = self._with_log_bands(f) if self.log_classifiers or self.log_energies else None  # once for every stage
        probs = np.zeros((n, len(FAMILIES)))
        if n:
            p = self.type_model_.predict_proba(self._type_inputs(f, logged, trim))
            for j, c in enumerate(self.type_model_.classes):
                probs[:, int(c)] = p[:, j]
        best = np.argmax(probs, axis=1)
        cut_sum = np.full(n, np.nan)
        cut_diff = np.full(n, np.nan)
        healthy = best == 0
        cut_sum[healthy] = 0.0
        cut_diff[healthy] = 0.0
        rotor_probs = np.zeros((n, self.vehicle.n_rotors))
        rotor_x = self._rotor_inputs(f, logged, trim)
        for name, model in self.rotor_models_.items():
            fi = FAMILIES.index(name)
            if isinstance(model, int):
                rotor_probs[:, model - 1] += probs[:, fi]
            elif n:
                pr = model.predict_proba(rotor_x)
                for j, r in enumerate(model.classes):
                    rotor_probs[:, int(r) - 1] += probs[:, fi] * pr[:, j]
            sel = best == fi
            if name in self.estimators_ and sel.any():
                part = (None if logged is None else logged[sel]), (None if trim is None else trim[sel])
                est = self._estimate(name, self._estimator_inputs(f[sel], *part))
                cut_sum[sel] = est[:, 0]
                if est.shape[1] > 1:
                    cut_diff[sel] = np.minimum(est[:, 1], est[:, 0])
        return Predictions(t_end, probs, cut_sum, cut_diff, rotor_probs, f, trim)
