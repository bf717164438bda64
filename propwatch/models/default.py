"""The built-in model: trained once on a simulated F450 campaign, then cached on disk.

The cache folder is ``$PROPWATCH_CACHE``, else ``$XDG_CACHE_HOME/propwatch``, else
``~/.cache/propwatch``; the model is ``default-f450-<key>.pwm`` there, where ``<key>`` changes
with the model format, the propwatch and simulator versions and the recipe, so an upgrade
retrains instead of loading a stale file. Delete the file (or the folder) to force retraining.
Within a process the model is also kept in memory after the first call.

The recipe uses the ``portable`` preset (no trim history): the built-in model watches flights of
airframes it was never trained on, where an uncalibrated trim history reads the airframe's own
trim as damage. docs/results.md has what the recipe measures.
"""

from __future__ import annotations

import logging
from pathlib import Path

from propwatch import __version__
from propwatch.cache import cache_dir, cache_key
from propwatch.errors import ModelError
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.models.modelfile import FORMAT_VERSION, load_model, save_model
from propwatch.progress import Progress
from propwatch.sim_version import SIM_VERSION

log = logging.getLogger(__name__)

#: The paper's 18 propellers on rotor 1 plus 12 healthy flights of other seeds, 60 s flights,
#: symmetry augmentation to the other rotors, the fast extractor on all signals.
RECIPE = {
    "campaign": "paper",
    "rotors": "1",
    "vehicle": "f450",
    "duration": 60.0,
    "seed": 0,
    "extra_healthy": 12,
    "augment": "symmetry",
    "preset": "portable",
}

_memory: dict[Path, Cascade] = {}


def default_model_path() -> Path:
    """Where the default model is cached (it may not exist yet)."""
    key = cache_key({"recipe": RECIPE, "format": FORMAT_VERSION, "propwatch": __version__, "sim": SIM_VERSION})
    return cache_dir() / f"default-f450-{key}.pwm"


def train_default(progress: Progress | None = None) -> Cascade:
    """Simulate the recipe's campaign and train a cascade on it (a minute or two on 2 cores)."""
    from propwatch.sim import campaign

    flights = campaign(
        RECIPE["campaign"],
        rotors=RECIPE["rotors"],
        vehicle=RECIPE["vehicle"],
        duration=RECIPE["duration"],
        seed=RECIPE["seed"],
        extra_healthy=RECIPE["extra_healthy"],
        progress=progress,
    )
    cascade = Cascade(FeatureConfig(), preset=RECIPE["preset"], augment=RECIPE["augment"], seed=RECIPE["seed"])
    return cascade.fit(flights, progress=progress)


def default_model(progress: Progress | None = None) -> Cascade:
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
