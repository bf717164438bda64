"""propwatch's cache folder, and arrays computed once and kept there.

The folder is ``$PROPWATCH_CACHE``, else ``$XDG_CACHE_HOME/propwatch``, else
``~/.cache/propwatch``. It holds the default model, the demo's flights and tables that cost more
to compute than to read (the fast feature extractor's projections: their filter design needs
``scipy.signal``, whose import alone takes most of a short command's start-up). Everything in it
can be deleted; it is made again when needed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from propwatch.atomic import atomic_write
from propwatch.errors import InvalidValueError

log = logging.getLogger(__name__)

CACHE_ENV = "PROPWATCH_CACHE"


def cache_dir() -> Path:
    """``$PROPWATCH_CACHE``, else ``$XDG_CACHE_HOME/propwatch``, else ``~/.cache/propwatch`` (not created here)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "propwatch"


def cache_key(parts: Any) -> str:
    """A short hash of ``parts`` (JSON-serialisable) for a cache file's name."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:12]


def cached_arrays(
    name: str,
    parts: Mapping[str, Any],
    compute: Callable[[], dict[str, np.ndarray]],
    shapes: Mapping[str, tuple[int, ...]],
) -> dict[str, np.ndarray]:
    """The arrays ``compute()`` returns for ``parts``, named and shaped as ``shapes`` says: read
    from ``<name>-<key>.npz`` in the cache folder when it holds exactly those, else computed and
    written there (atomically, so processes computing the same file at once never read half of
    one; a truncated or foreign file is replaced). A cache that cannot be written costs only the
    computation."""
    path = cache_dir() / f"{name}-{cache_key(parts)}.npz"
    try:
        with np.load(path, allow_pickle=False) as z:
            stored = {k: z[k] for k in z.files}
        if {k: v.shape for k, v in stored.items()} == dict(shapes):
            return stored
        log.warning("cache file %s holds other arrays; computing it again", path)
    except FileNotFoundError:
        pass
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        log.warning("cache file %s is unreadable (%s); computing it again", path, exc)
    arrays = compute()
    try:
        with atomic_write(path, "wb") as fh:
            np.savez(fh, **arrays)
    except (OSError, InvalidValueError) as exc:
        log.debug("could not cache %s: %s", path, exc)
    return arrays
