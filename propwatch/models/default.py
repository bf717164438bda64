"""The built-in model: trained once on a small simulated F450 campaign, then cached on disk.

The cache folder is ``$PROPWATCH_CACHE`` when set, else ``~/.cache/propwatch``; the model is
``default-f450-<key>.pwm`` there, where ``<key>`` changes with the model format version, the
propwatch and simulator versions and the training recipe, so an upgrade retrains instead of loading a stale
file. Delete the file (or the folder) to force retraining. Within a process the model is
also kept in memory after the first call.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

from propwatch import __version__
from propwatch.errors import ModelError
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.models.modelfile import FORMAT_VERSION, load_model, save_model

log = logging.getLogger(__name__)

CACHE_ENV = "PROPWATCH_CACHE"
#: The default model's training recipe: the paper's 18 propellers on rotor 1, 60 s flights,
#: symmetry augmentation to the other rotors, the fast extractor on all signals, plus
#: ``extra_healthy`` healthy flights of other seeds. The paper's campaign has one healthy
#: flight; measured on 12 simulated healthy 2-minute flights of unseen seeds with the replay's
#: 10-window decision, 4 extra healthy flights left 1 of them declared damaged at some point,
#: 12 extra none (24 extra: 1), the damaged acceptance flights all found either way. With the
#: cascade's |roll/pitch trim| inputs (propwatch 0.4), 12 healthy 2-minute flights of seeds
#: 700000 + i: none declared damaged, 0.6 % of windows looked damaged (paper inputs: 1.2 %);
#: acceptance 7/8 as before, and the real prop-13 log's verdict rotor 1, asymmetric, cut sum
#: 15.3 mm, difference 15.2 mm (truth 0/15 mm); with log energies and three MLPs in the size
#: stage, 15.2 mm (std 1.0) and 15.0 mm (std 0.9), acceptance 7/8. With the log inputs to the
#: type and rotor SVMs (0.5): 15.1 mm (std 1.0) and 14.9 mm (std 0.9), first declared at 4.2 s
#: (rotor 1; it was rotor 4 at take-off), acceptance 7/8, the 12 healthy flights none declared,
#: 0.5 % of windows looked damaged.
#: No cross block (measured with the paper's stage inputs): on simulator version 5 it raised the
#: real prop-13 log's mean rotor-1 probability from 0.33 to 0.68 (the verdict is rotor 1,
#: asymmetric, 15.5 mm either way), but
#: ``benchmarks/bench_replay.py --only acceptance`` fell from 7/8 to 6/8 (longitudinal 20-20 on
#: rotor 4 named rotor 3: this recipe's rotor stage learns the other rotors from copies).
#: No trim history (``trim_windows`` 0): the default model watches flights of airframes it was
#: not trained on (any real F450), where an uncalibrated history reads the airframe's own trim as
#: damage. Measured with a 50-window history (propwatch 0.6): on the training airframe, 12 healthy
#: 2-minute flights none declared (0.1 % of windows looked damaged), acceptance 8/8; but 10 of
#: 12 healthy flights of another simulated airframe declared damaged (46 % of windows), and for
#: the real prop-13 log a cut sum of 29.1 mm (std 5.0; truth 15 mm), first declared on rotor 3.
#: Without it (this recipe): 0 of 12 declared on the training airframe (0.5 % of windows), 0 of
#: 12 on the other (2.5 %), acceptance 7/8 (symmetric 10 mm inconclusive), the real log 15.1 mm
#: (std 1.0) and 14.9 mm (std 0.9), rotor 1 from 4.2 s. Train a model on your own vehicle's
#: flights, or calibrate one with a history (``propwatch calibrate``), to get the history's gain.
RECIPE = {
    "campaign": "paper",
    "rotors": "1",
    "vehicle": "f450",
    "duration": 60.0,
    "seed": 0,
    "augment": "symmetry",
    "extra_healthy": 12,
    "trim_windows": 0,
}

#: progress(stage, fraction): stage "simulate" or "train", fraction 0..1.
StageProgress = Callable[[str, float], None]

_memory: dict[Path, Cascade] = {}


def cache_dir() -> Path:
    """``$PROPWATCH_CACHE`` or ``~/.cache/propwatch`` (not created here)."""
    env = os.environ.get(CACHE_ENV)
    return Path(env).expanduser() if env else Path.home() / ".cache" / "propwatch"


def default_model_path() -> Path:
    """Where the default model is cached (it may not exist yet)."""
    from propwatch.sim import SIM_VERSION

    key = json.dumps(
        {"recipe": RECIPE, "format": FORMAT_VERSION, "propwatch": __version__, "sim": SIM_VERSION}, sort_keys=True
    )
    return cache_dir() / f"default-f450-{hashlib.sha256(key.encode()).hexdigest()[:12]}.pwm"


def extra_healthy_specs(count: int) -> list:
    """FlightSpecs of ``count`` healthy flights on seeds 900000 + i, which no campaign uses."""
    from propwatch.labels import DamageLabel
    from propwatch.sim import FlightSpec

    return [FlightSpec(DamageLabel.none(), 900_000 + i, {"campaign": "extra-healthy"}) for i in range(count)]


def train_default(progress: StageProgress | None = None) -> Cascade:
    """Simulate the recipe's campaign and train a cascade on it (about a minute on 2 cores)."""
    from propwatch.sim import campaign, simulate_batch

    flights = campaign(
        RECIPE["campaign"],
        rotors=RECIPE["rotors"],
        vehicle=RECIPE["vehicle"],
        duration=RECIPE["duration"],
        seed=RECIPE["seed"],
        progress=(lambda f: progress("simulate", f)) if progress else None,
    )
    flights += simulate_batch(RECIPE["vehicle"], extra_healthy_specs(RECIPE["extra_healthy"]), RECIPE["duration"])
    cascade = Cascade(FeatureConfig(), augment=RECIPE["augment"], seed=RECIPE["seed"], trim_windows=RECIPE["trim_windows"])
    return cascade.fit(flights, progress=(lambda d, n, _: progress("train", d / n)) if progress else None)


def default_model(progress: StageProgress | None = None) -> Cascade:
    """The built-in F450 model: from memory, else the cache file, else trained and cached."""
    path = default_model_path()
    if path in _memory:
        return _memory[path]
    model = None
    if path.is_file():
        try:
            model = load_model(path)
        except ModelError as exc:
            log.warning("cached default model %s is unusable (%s); retraining", path, exc)
    if model is None:
        log.info("training the default model (cached at %s)", path)
        model = train_default(progress)
        try:
            save_model(model, path)
        except OSError as exc:
            log.warning("could not cache the default model at %s: %s", path, exc)
    _memory[path] = model
    return model
