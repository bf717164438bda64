"""Model files: one zip archive holding everything a cascade needs to predict, without pickle.

Members: ``model.json`` (format version, propwatch version, feature config, vehicle, families,
cascade parameters, training summary) and ``arrays.npz`` (every stage's arrays: the SVMs'
scaler, coefficients and calibration, the MLPs' weights), read with ``allow_pickle=False``.
Nothing in the file is executable, so opening an untrusted one cannot run code. The SVM stages
are stored as arrays rather than skops files; see :mod:`propwatch.models.linear` for why.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from propwatch import __version__
from propwatch.atomic import atomic_write
from propwatch.errors import InputNotFoundError, ModelError
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.models.linear import LinearProb
from propwatch.models.mlp import MLPAverage
from propwatch.vehicle import Vehicle

FORMAT = "propwatch-model"
FORMAT_VERSION = 6
#: Versions this propwatch reads: 2 has no ``cross`` in its feature config (the paper's
#: features); 2 and 3 have no ``abs_trim``, ``log_energies`` and ``mlp_members`` in their
#: parameters (the paper's stage inputs) and one MLP a family directly under ``mlp/<family>/``;
#: 2 to 4 have no ``log_classifiers`` (plain inputs to the type and rotor SVMs); 2 to 5 have no
#: ``trim_windows`` and ``healthy_trim`` (no trim history).
READS_VERSIONS = (2, 3, 4, 5, 6)


def save_model(cascade: Cascade, path: str | Path) -> Path:
    """Write a fitted cascade to ``path`` (temporary file, then rename)."""
    cascade._check_fitted()
    path = Path(path)
    meta: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "propwatch_version": __version__,
        "feature_config": cascade.feature_config.to_dict(),
        "vehicle": cascade.vehicle.to_dict(),
        "families": list(cascade.families),
        "missing_families": list(cascade.missing_families),
        "params": cascade.params(),
        "healthy_trim": cascade.healthy_trim_.tolist(),
        "estimators": sorted(cascade.estimators_),
        "rotor_models": {k: (v if isinstance(v, int) else f"rotor/{k}/") for k, v in cascade.rotor_models_.items()},
        "summary": cascade.summary_,
    }
    arrays: dict[str, np.ndarray] = dict(cascade.type_model_.to_arrays("type/"))
    for name, mlp in cascade.estimators_.items():
        arrays.update(mlp.to_arrays(f"mlp/{name}/"))
    for name, model in cascade.rotor_models_.items():
        if not isinstance(model, int):
            arrays.update(model.to_arrays(f"rotor/{name}/"))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("model.json", json.dumps(meta, indent=1, default=_json_default))
        z.writestr("arrays.npz", buf.getvalue())
    return path


def read_model_meta(path: str | Path) -> dict[str, Any]:
    """The ``model.json`` record of a model file (checked format and version)."""
    with _open(Path(path)) as z:
        return _meta(z, Path(path))


def load_model(path: str | Path) -> Cascade:
    """Read a model file; ModelError for a corrupt file, another format version or unsafe content."""
    path = Path(path)
    with _open(path) as z:
        meta = _meta(z, path)
        try:
            cascade = Cascade.from_params(FeatureConfig.from_dict(meta["feature_config"]), meta["params"])
            cascade.vehicle = Vehicle.from_dict(meta["vehicle"])
            cascade.families = tuple(meta["families"])
            cascade.healthy_trim_ = np.asarray(meta.get("healthy_trim", [0.0, 0.0, 0.0]), dtype=np.float64).reshape(3)
            cascade.summary_ = meta["summary"]
            with np.load(io.BytesIO(z.read("arrays.npz")), allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
            cascade.estimators_ = {name: MLPAverage.from_arrays(arrays, f"mlp/{name}/") for name in meta["estimators"]}
            cascade.type_model_ = LinearProb.from_arrays(arrays, "type/")
            cascade.rotor_models_ = {
                k: (int(v) if isinstance(v, int) else LinearProb.from_arrays(arrays, v))
                for k, v in meta["rotor_models"].items()
            }
        except ModelError:
            raise
        except (KeyError, TypeError, ValueError, zipfile.BadZipFile, OSError) as exc:
            raise ModelError(f"model file {path} is incomplete or corrupt ({type(exc).__name__}: {exc})") from None
    n_classes = len(cascade.type_model_.classes)
    if n_classes != len(cascade.families):
        raise ModelError(f"model file {path} is inconsistent: {n_classes} type classes for families {cascade.families}")
    widths = {
        "type": ({cascade.type_model_.n_features}, cascade.n_type_inputs),
        "size": ({m.n_inputs for m in cascade.estimators_.values()} or {cascade.n_size_inputs}, cascade.n_size_inputs),
        "rotor": (
            {m.n_features for m in cascade.rotor_models_.values() if not isinstance(m, int)} or {cascade.n_rotor_inputs},
            cascade.n_rotor_inputs,
        ),
    }
    for stage, (found, expected) in widths.items():
        if found != {expected}:
            raise ModelError(
                f"model file {path} is inconsistent: its {stage} stage takes {sorted(found)} inputs, its "
                f"feature config and parameters give {expected}"
            )
    return cascade


def _open(path: Path) -> zipfile.ZipFile:
    if not path.is_file():
        raise InputNotFoundError(f"model file not found: {path}")
    try:
        return zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ModelError(f"{path} is not a propwatch model file or is truncated ({exc})") from None


def _meta(z: zipfile.ZipFile, path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(z.read("model.json"))
    except KeyError:
        raise ModelError(f"{path} is not a propwatch model file (no model.json)") from None
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise ModelError(f"model file {path} is corrupt ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelError(f"{path} is not a propwatch model file")
    version = meta.get("format_version")
    if version not in READS_VERSIONS:
        raise ModelError(
            f"model file {path} has format version {version} (written by propwatch "
            f"{meta.get('propwatch_version', '?')}); this propwatch ({__version__}) reads versions "
            f"{', '.join(map(str, READS_VERSIONS))}: retrain it with `propwatch train`"
        )
    return meta


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
