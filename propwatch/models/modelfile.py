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
import zlib
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from propwatch import __version__
from propwatch.atomic import atomic_write
from propwatch.errors import InvalidValueError, ModelError
from propwatch.labels import FAMILIES
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.models.linear import LinearProb
from propwatch.models.mlp import MLPAverage
from propwatch.models.novelty import BLOCKS as NOVELTY_BLOCKS
from propwatch.models.novelty import NoveltyStage
from propwatch.models.presets import PRESETS, Design
from propwatch.models.transfer import FeatureAdapter
from propwatch.paths import check_input
from propwatch.vehicle import Vehicle

FORMAT = "propwatch-model"
FORMAT_VERSION = 12
READS_VERSIONS = (2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)

#: Formats 2 to 6 stored the cascade's design as flags in ``params``; a format that did not
#: store a flag yet had this value (2 and 3: the paper's stage inputs and one MLP a family; 2
#: to 4: plain SVM inputs; 2 to 5: no trim history). Format 2 also has no ``cross`` in its
#: feature config (read by FeatureConfig.from_dict). :func:`_legacy_design` maps the flags onto
#: input blocks; format 7 on stores the design itself (format 8 adds the feature config's
#: ``anti_alias``, off when absent; format 9 the novelty stage, the healthy profile, a
#: calibration's feature adapter and healthy-only models, none of them in older files; format
#: 10 ``healthy_gate``, false when absent; format 11 designs may name the averaged block
#: ``cross_history``, which older designs do not; format 12 the family stage, absent from
#: older designs and files).
LEGACY_FLAGS: dict[str, Any] = {
    "abs_trim": False,
    "log_energies": False,
    "mlp_members": 1,
    "log_classifiers": False,
    "trim_windows": 0,
}


def _legacy_design(params: dict[str, Any], config: FeatureConfig) -> Design:
    """The design that formats 2 to 6 describe with ``LEGACY_FLAGS`` (named after the preset
    it is, for ``config``'s features, if any)."""
    f = {k: params.get(k, v) for k, v in LEGACY_FLAGS.items()}
    logs, trim, history = bool(f["log_classifiers"]), bool(f["abs_trim"]), int(f["trim_windows"]) > 0
    size_trim = ("trim_size",) if trim else ()
    type_inputs = (
        (("log_bands", "log_torque_spread") + (("log_trim_size",) if trim else ()) if logs else ())
        + ("bands", "torque_moments") + size_trim
        + ((("log_trim_history_size",) if logs else ()) + ("trim_history_size",) if history else ())
    )
    legacy = Design(
        "legacy",
        type_inputs=type_inputs,
        size_inputs=("log_bands" if f["log_energies"] else "bands", "torque_moments", *size_trim)
        + (("trim_history_size",) if history else ()),
        rotor_inputs=("log_bands" if logs else "bands", "cross", "torque_moments") + (("trim_history",) if history else ()),
        svm_c=0.03 if logs else 0.1,
        mlp_members=int(f["mlp_members"]),
        trim_windows=int(f["trim_windows"]),
    )
    fitted = legacy.for_features(config)
    for p in PRESETS.values():  # formats 2 to 6 had no family stage
        named = replace(p.for_features(config), family_inputs=())
        if replace(fitted, name=p.name) == named:
            return named
    return legacy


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
        "novelty_blocks": None if cascade.novelty_ is None else list(cascade.novelty_.blocks),
        "healthy_gate": cascade.healthy_gate_,
        "family_model": cascade.family_model_ is not None,
    }
    arrays: dict[str, np.ndarray] = {} if cascade.type_model_ is None else dict(cascade.type_model_.to_arrays("type/"))
    if cascade.family_model_ is not None:
        arrays.update(cascade.family_model_.to_arrays("family/"))
    if cascade.novelty_ is not None:
        arrays.update(cascade.novelty_.to_arrays("novelty/"))
    if cascade.healthy_profile_ is not None:
        arrays["profile/healthy"] = cascade.healthy_profile_
    if cascade.adapter_ is not None:
        arrays.update(cascade.adapter_.to_arrays("adapter/"))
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


#: Bounds checked before anything is read: the members' uncompressed sizes and the arrays'.
MAX_JSON_BYTES = 16 << 20
MAX_ARRAYS_BYTES = 512 << 20
MAX_ARRAYS = 4096
_MEMBERS = ("model.json", "arrays.npz")
_NPY_HEADERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


def load_model(path: str | Path) -> Cascade:
    """Read a model file; ModelError for a corrupt file, another format version or unsafe content.

    Nothing is read before its size is known to be bounded (zip members, array headers), and
    every field is checked (types, finite numbers, rotors of the vehicle), so a hostile file
    costs no more memory than a real one and never runs code.
    """
    path = Path(path)
    with _open(path) as z:
        meta = _meta(z, path)
        try:
            config = FeatureConfig.from_dict(meta["feature_config"])
            params = dict(meta["params"])
            if meta["format_version"] < 7:
                params["design"] = _legacy_design(params, config).to_dict()
            cascade = Cascade.from_params(config, params)
            cascade.vehicle = Vehicle.from_dict(meta["vehicle"])
            cascade.families = tuple(_families(meta["families"]))
            cascade.healthy_trim_ = _finite(np.asarray(meta.get("healthy_trim", [0.0, 0.0, 0.0]), dtype=np.float64).reshape(3))
            cascade.summary_ = meta["summary"] if isinstance(meta["summary"], dict) else {}
            arrays = _arrays(z.read("arrays.npz"))
            cascade.estimators_ = {
                name: MLPAverage.from_arrays(arrays, f"mlp/{name}/") for name in _families(meta["estimators"], damaged=True)
            }
            blocks = meta.get("novelty_blocks")
            if blocks is not None:
                if not isinstance(blocks, list) or any(b not in NOVELTY_BLOCKS for b in blocks):
                    raise TypeError("novelty_blocks is not a list of novelty input blocks")
                cascade.novelty_ = NoveltyStage.from_arrays(arrays, "novelty/", blocks)
                if "profile/healthy" in arrays:
                    cascade.healthy_profile_ = np.asarray(arrays["profile/healthy"], dtype=np.float64).reshape(cascade.novelty_.mean.shape)
            if any(k.startswith("adapter/") for k in arrays):
                cascade.adapter_ = FeatureAdapter.from_arrays(arrays, "adapter/", config)
            gate = meta.get("healthy_gate", False)
            if not isinstance(gate, bool) or (gate and (cascade.novelty_ is None or cascade.adapter_ is None)):
                raise TypeError("healthy_gate is not a flag of a calibrated model with a novelty stage")
            cascade.healthy_gate_ = gate
            if cascade.families == ("none",):
                if cascade.novelty_ is None:
                    raise ModelError("a healthy-only model without its novelty stage")
                cascade.type_model_ = None
            else:
                cascade.type_model_ = LinearProb.from_arrays(arrays, "type/")
            family = meta.get("family_model", False)
            if not isinstance(family, bool) or (family and (cascade.type_model_ is None or not cascade.design.family_inputs)):
                raise TypeError("family_model is not a flag of a cascade whose design has a family stage")
            cascade.family_model_ = LinearProb.from_arrays(arrays, "family/") if family else None
            rotor_models = meta["rotor_models"]
            if not isinstance(rotor_models, dict):
                raise TypeError("rotor_models is not a table")
            cascade.rotor_models_ = {
                k: (_rotor(v, cascade.vehicle.n_rotors) if isinstance(v, int) else LinearProb.from_arrays(arrays, str(v)))
                for k, v in zip(_families(list(rotor_models), damaged=True), rotor_models.values())
            }
        except ModelError as exc:
            raise ModelError(f"model file {path}: {exc}") from None
        except (InvalidValueError, KeyError, TypeError, ValueError, IndexError, RecursionError, zipfile.BadZipFile,
                OSError, EOFError, zlib.error, NotImplementedError, RuntimeError) as exc:
            raise ModelError(f"model file {path} is incomplete or corrupt ({type(exc).__name__}: {exc})") from None
    if cascade.novelty_ is not None and cascade.novelty_.mean.shape[0] != len(cascade.novelty_names):
        raise ModelError(f"model file {path} is inconsistent: its novelty stage takes {cascade.novelty_.mean.shape[0]} inputs, "
                         f"its feature config gives {len(cascade.novelty_names)}")
    if cascade.type_model_ is None:
        return cascade
    n_classes = len(cascade.type_model_.classes)
    if n_classes != len(cascade.families):
        raise ModelError(f"model file {path} is inconsistent: {n_classes} type classes for families {cascade.families}")
    damaged = {FAMILIES.index(f) for f in cascade.families} - {0}
    if cascade.family_model_ is not None and {int(c) for c in cascade.family_model_.classes} - damaged:
        raise ModelError(f"model file {path} is inconsistent: its family stage's classes are not damage families of {cascade.families}")
    bad_rotors = [
        int(r) for m in cascade.rotor_models_.values() if not isinstance(m, int) for r in m.classes
        if not 1 <= int(r) <= cascade.vehicle.n_rotors
    ]
    if bad_rotors:
        raise ModelError(f"model file {path} names rotors {bad_rotors} of a {cascade.vehicle.n_rotors}-rotor vehicle")
    widths = {
        "type": {cascade.type_model_.n_features},
        "family": set() if cascade.family_model_ is None else {cascade.family_model_.n_features},
        "size": {m.n_inputs for m in cascade.estimators_.values()},
        "rotor": {m.n_features for m in cascade.rotor_models_.values() if not isinstance(m, int)},
    }
    for stage, found in widths.items():
        expected = len(cascade.input_names(stage))
        if found - {expected}:
            raise ModelError(
                f"model file {path} is inconsistent: its {stage} stage takes {sorted(found)} inputs, its "
                f"feature config and design give {expected}"
            )
    return cascade


def _families(names: Any, damaged: bool = False) -> list[str]:
    known = FAMILIES[1:] if damaged else FAMILIES
    if not isinstance(names, list) or any(n not in known for n in names) or len(set(names)) != len(names):
        raise ModelError(f"bad damage families {str(names)[:80]}: expected distinct names of {', '.join(known)}")
    return names


def _rotor(v: int, n_rotors: int) -> int:
    if not 1 <= v <= n_rotors:
        raise ModelError(f"rotor {v} of a {n_rotors}-rotor vehicle")
    return v


def _finite(a: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(a)):
        raise ModelError("non-finite numbers where the model needs finite ones")
    return a


def _arrays(data: bytes) -> dict[str, np.ndarray]:
    """The arrays of ``arrays.npz``, each header checked against its member's size before the
    data is read; numeric, finite arrays only."""
    with zipfile.ZipFile(io.BytesIO(data)) as npz:
        infos = npz.infolist()
        if len(infos) > MAX_ARRAYS:
            raise ModelError(f"{len(infos)} arrays (at most {MAX_ARRAYS})")
        out = {}
        for info in infos:
            _bounded(info, MAX_ARRAYS_BYTES)
            with npz.open(info) as f:
                version = np.lib.format.read_magic(f)
                header = _NPY_HEADERS.get(version)
                if header is None:
                    raise ModelError(f"array {info.filename} has .npy format version {version}")
                shape, _, dtype = header(f)  # the header alone, no data
                if dtype.hasobject or dtype.kind not in "biuf":
                    raise ModelError(f"array {info.filename} is not numeric ({dtype})")
                if int(np.prod(shape, dtype=np.int64)) * dtype.itemsize > info.file_size:
                    raise ModelError(f"array {info.filename} declares {shape} but its member holds {info.file_size} bytes")
            with npz.open(info) as f:
                arr = np.lib.format.read_array(f, allow_pickle=False)
            if arr.dtype.kind == "f":
                _finite(arr)
            out[info.filename.removesuffix(".npy")] = arr
    return out


def _bounded(info: zipfile.ZipInfo, limit: int) -> None:
    """A zip member that is safe to read: plain or deflated, not encrypted, at most ``limit`` bytes."""
    if info.flag_bits & 0x1:
        raise ModelError(f"member {info.filename} is encrypted")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise ModelError(f"member {info.filename} uses compression method {info.compress_type}")
    if info.file_size > limit:
        raise ModelError(f"member {info.filename} inflates to {info.file_size} bytes (at most {limit})")


def _open(path: Path) -> zipfile.ZipFile:
    check_input(path, what="model file")
    try:
        z = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise ModelError(f"{path} is not a propwatch model file or is truncated ({exc})") from None
    try:
        names = sorted(i.filename for i in z.infolist())
        if names != sorted(_MEMBERS):
            raise ModelError(f"{path} is not a propwatch model file (members {', '.join(names)[:120]})")
        for info in z.infolist():
            _bounded(info, MAX_JSON_BYTES if info.filename == "model.json" else MAX_ARRAYS_BYTES)
    except ModelError as exc:
        z.close()
        raise ModelError(f"{exc}" if str(path) in str(exc) else f"model file {path}: {exc}") from None
    return z


def _meta(z: zipfile.ZipFile, path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(z.read("model.json"))
    except KeyError:
        raise ModelError(f"{path} is not a propwatch model file (no model.json)") from None
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, RecursionError, zlib.error, NotImplementedError,
            RuntimeError) as exc:
        raise ModelError(f"model file {path} is corrupt ({type(exc).__name__}: {str(exc)[:200]})") from None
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
