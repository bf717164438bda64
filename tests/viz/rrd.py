"""Reading an .rrd back with Rerun's own reader (rerun.chunk.RrdReader, the catalog extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

TIMELINE = "flight_time"


class Entity:
    """Rows of one entity: ``static`` components and temporal ``rows`` sorted by flight time."""

    def __init__(self) -> None:
        self.static: dict[str, list] = {}
        self.times: list[float] = []
        self.row_ids: list[bytes] = []
        self.columns: dict[str, list] = {}

    def _order(self) -> list[int]:
        return sorted(range(len(self.times)), key=lambda i: (self.times[i], self.row_ids[i]))

    def column(self, component: str) -> list:
        """One list per temporal row (the component's instances), in time then logging order."""
        values = self.columns[component]
        return [values[i] for i in self._order()]

    def latest(self, component: str) -> dict[float, list]:
        """The last row logged at each time (what the viewer shows there)."""
        values = self.columns[component]
        return {self.times[i]: values[i] for i in self._order()}

    @property
    def t(self) -> np.ndarray:
        return np.sort(np.array(self.times))


def read(path: Path) -> dict[str, Entity]:
    """Every entity of the first recording in ``path``."""
    out: dict[str, Entity] = {}
    for chunk in RrdReader(path).stream():
        ent = out.setdefault(chunk.entity_path, Entity())
        batch = chunk.to_record_batch().to_pydict()
        comps = [k for k in batch if ":" in k and not k.startswith("rerun.")]
        if chunk.is_static:
            for k in comps:
                ent.static[k] = batch[k][-1]
            continue
        n = chunk.num_rows
        ent.times += [td.total_seconds() for td in batch[TIMELINE]]
        ent.row_ids += batch["rerun.controls.RowId"]
        for k in list(ent.columns) + [c for c in comps if c not in ent.columns]:
            ent.columns.setdefault(k, [None] * (len(ent.times) - n))
            ent.columns[k] += batch[k] if k in batch else [None] * n
    return out


def blueprint_entities(path: Path) -> set[str]:
    """Entity paths of the first blueprint store in ``path`` (empty when there is none)."""
    reader = RrdReader(path)
    stores = reader.blueprints()
    if not stores:
        return set()
    return {c.entity_path for c in reader.stream(store=stores[0])}


def blueprint_texts(path: Path) -> list[str]:
    """Every string value stored in the blueprint (view names, origins...)."""
    reader = RrdReader(path)
    out: list[str] = []
    for chunk in reader.stream(store=reader.blueprints()[0]):
        for values in chunk.to_record_batch().to_pydict().values():
            for v in values:
                if isinstance(v, list):
                    out += [x for x in v if isinstance(x, str)]
                elif isinstance(v, str):
                    out.append(v)
    return out


def blueprint_components(path: Path) -> dict[str, dict[str, object]]:
    """The active (last) blueprint of ``path``: component values by entity path, temporal rows and
    static ones merged (a component's value is its first instance list, unwrapped when single)."""
    reader = RrdReader(path)
    out: dict[str, dict[str, object]] = {}
    for chunk in reader.stream(store=reader.blueprints()[-1]):
        batch = chunk.to_record_batch().to_pydict()
        for k, values in batch.items():
            if ":" in k and not k.startswith("rerun.") and values and values[-1] is not None:
                v = values[-1]
                out.setdefault(chunk.entity_path, {})[k] = v[0] if isinstance(v, list) and len(v) == 1 else v
    return out


def signal(entities: dict[str, Entity], flight, name: str) -> tuple[np.ndarray, np.ndarray, dict]:
    """One raw signal of ``flight`` read back: its times, its (N, width) values and its entity's
    static components (the entity may hold other signals logged at the same instants)."""
    from propwatch.viz.entities import signal_slots

    slot = signal_slots(flight.streams())[name]
    e = entities[slot.entity]
    rows = np.array(e.column("Scalars:scalars"), dtype=np.float64)
    return e.t, rows[:, slot.start : slot.start + slot.width], e.static
