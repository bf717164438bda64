"""The decision layer: per-window estimates in, damage events out, with hysteresis.

Damage is declared when ``P(damage) = 1 - P(none)`` averaged over the last ``declare_windows``
windows reaches ``declare_prob``, and cleared when its average over the last ``clear_windows``
windows falls to ``clear_prob``; each change of state starts the count afresh. (A mean rather
than "every window above": per-window estimates are noisy, and one low window should not
reset a detection.) While declared, the layer keeps running means of the rotor probabilities,
the family probabilities and the cut estimates (with their spread), from the windows that are
not unfamiliar (a cascade's window unlike its training windows still votes on P(damage)); when
every declared window is unfamiliar they come from those, and the summary says so. A flight
mostly unfamiliar is never called healthy.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.replay.events import Estimate, Event, Summary

DAMAGE_FAMILIES = ("sym_asym", "longitudinal")


@dataclass(frozen=True)
class DecisionConfig:
    """Hysteresis thresholds (mean probabilities) and how many windows each mean covers."""

    declare_prob: float = 0.7
    clear_prob: float = 0.3
    #: 10 windows (1.4 s of strides): over 5, 4 of 12 simulated healthy 2-minute flights were
    #: declared damaged at some point by the default model; over 10 none, and the damaged
    #: acceptance flights were declared 2.5-4.5 s into the flight (benchmarks/bench_replay.py).
    declare_windows: int = 10
    clear_windows: int = 10

    def __post_init__(self) -> None:
        if not 0.0 <= self.clear_prob < self.declare_prob <= 1.0:
            raise InvalidValueError(
                f"need 0 <= clear_prob < declare_prob <= 1, got {self.clear_prob} and {self.declare_prob}"
            )
        if self.declare_windows < 1 or self.clear_windows < 1:
            raise InvalidValueError("declare_windows and clear_windows must be >= 1")


class _Votes:
    """Sums over windows that vote for damage: rotor and family probabilities, cuts."""

    def __init__(self, n_rotors: int) -> None:
        self.n = 0
        self.rotor = np.zeros(n_rotors)
        self.family = dict.fromkeys(DAMAGE_FAMILIES, 0.0)
        self.cuts: dict[str, list[tuple[float, float]]] = {f: [] for f in DAMAGE_FAMILIES}

    def add(self, e: Estimate) -> None:
        self.n += 1
        if self.rotor.size:
            self.rotor += np.asarray(e.rotor_probs, dtype=np.float64)
        for f in DAMAGE_FAMILIES:
            self.family[f] += float(e.type_probs.get(f, 0.0))
        if e.family in DAMAGE_FAMILIES:  # the window's cut estimates belong to its best family
            self.cuts[e.family].append((float(e.cut_sum_mm), float(e.cut_diff_mm)))


class _Running:
    """The votes of the windows spent declared (or of a declaring streak): those of familiar
    windows when there are any, else of every window (the estimate then rests on windows unlike
    the training flights, and says so), and where novel windows moved most."""

    def __init__(self, n_rotors: int) -> None:
        self.n = 0
        self.changes: dict[str, int] = {}  # where novel windows moved most, and how often
        self.familiar = _Votes(n_rotors)
        self.every = _Votes(n_rotors)

    def add(self, e: Estimate) -> None:
        self.n += 1
        if e.change:
            key = e.change.split(" (")[0]
            self.changes[key] = self.changes.get(key, 0) + 1
        self.every.add(e)
        if not e.unfamiliar:
            self.familiar.add(e)

    def extend(self, others: list[Estimate]) -> None:
        for e in others:
            self.add(e)

    @property
    def votes(self) -> _Votes:
        return self.familiar if self.familiar.n else self.every

    @property
    def from_unfamiliar(self) -> bool:
        """True when every window that voted was unfamiliar."""
        return self.every.n > 0 and self.familiar.n == 0

    @property
    def best_rotor(self) -> int | None:
        v = self.votes
        return int(np.argmax(v.rotor)) + 1 if v.rotor.size and v.n else None

    @property
    def best_family(self) -> str | None:
        v = self.votes
        if not any(v.family.values()):
            return None
        return max(DAMAGE_FAMILIES, key=lambda f: v.family[f])

    @property
    def change(self) -> str | None:
        """The most frequent place of change among the windows, without its size."""
        return max(self.changes, key=lambda k: self.changes[k]) if self.changes else None

    def cut(self) -> tuple[float | None, float | None, float | None, float | None]:
        """Mean and std of cut sum and difference over the windows of the best family."""
        if self.best_family is None:
            return None, None, None, None
        values = np.asarray(self.votes.cuts[self.best_family], dtype=np.float64).reshape(-1, 2)
        out: list[float | None] = []
        for col in (0, 1):
            v = values[:, col]
            v = v[np.isfinite(v)]
            out += [float(v.mean()), float(v.std())] if v.size else [None, None]
        return out[0], out[1], out[2], out[3]


def _mean_damage(estimates: list[Estimate]) -> float:
    return float(np.mean([e.damage_prob for e in estimates]))


class DecisionLayer:
    """Feed estimates in order with :meth:`update`; it returns the events they trigger."""

    def __init__(
        self, n_rotors: int, config: DecisionConfig | None = None, trained_max_sum_mm: dict[str, float] | None = None
    ) -> None:
        """``trained_max_sum_mm`` (``Cascade.trained_max_sum_mm``): per family the largest cut sum
        the model was trained on, so the summary can say when its estimate is beyond it.
        ``n_rotors`` 0: a healthy-only model, with no rotor, type or size."""
        self.config = config or DecisionConfig()
        self.trained_max_sum_mm = dict(trained_max_sum_mm or {})
        self.n_rotors = int(n_rotors)
        self.declared = False
        self._recent: deque[Estimate] = deque(maxlen=max(self.config.declare_windows, self.config.clear_windows))
        self._stats = _Running(self.n_rotors)  # over every window spent declared
        self._n = 0
        self._n_damaged = 0  # windows with P(damage) >= 0.5
        self._n_declared = 0
        self._n_after_first = 0  # windows from the first declaration on
        self._n_unfamiliar = 0
        self.first_detected_s: float | None = None
        self.events: list[Event] = []

    def update(self, e: Estimate) -> list[Event]:
        """Account for one window; return the events (zero or one) it triggers."""
        c = self.config
        self._n += 1
        self._n_damaged += e.damage_prob >= 0.5
        self._n_unfamiliar += e.unfamiliar
        self._recent.append(e)
        out: list[Event] = []
        if not self.declared:
            streak = list(self._recent)[-c.declare_windows :]
            if len(streak) == c.declare_windows and _mean_damage(streak) >= c.declare_prob:
                self.declared = True
                # the streak's earlier windows count as declared; this one is counted below
                self._stats.extend(streak[:-1])
                self._n_declared += len(streak) - 1
                if self.first_detected_s is None:
                    self.first_detected_s = float(e.t)
                    self._n_after_first = len(streak) - 1
                run = _Running(self.n_rotors)
                run.extend(streak)
                out.append(self._event(e.t, "damage_declared", run))
                self._recent.clear()
        else:
            streak = list(self._recent)[-c.clear_windows :]
            if len(streak) == c.clear_windows and _mean_damage(streak) <= c.clear_prob:
                self.declared = False
                out.append(self._event(e.t, "damage_cleared", self._stats))
                self._recent.clear()
        if self.declared:
            self._n_declared += 1
            self._stats.add(e)
        if self.first_detected_s is not None:
            self._n_after_first += 1
        self.events += out
        return out

    @staticmethod
    def _event(t: float, kind: str, stats: _Running) -> Event:
        cut_sum, _, cut_diff, _ = stats.cut()
        return Event(float(t), kind, stats.best_rotor, stats.best_family, cut_sum, cut_diff)

    def summary(self) -> Summary:
        """The verdict so far.

        ``damaged`` when damage was declared and the windows spent declared are at least half of
        the windows since the first declaration; ``inconclusive`` when it was declared but mostly
        cleared since, or when there are fewer windows than a declaration needs; else ``healthy``.
        """
        frac = self._n_damaged / self._n if self._n else 0.0
        unfamiliar = self._n_unfamiliar / self._n if self._n else 0.0
        if self.first_detected_s is None:
            enough = self._n >= self.config.declare_windows
            verdict = "healthy" if enough and 2 * self._n_unfamiliar <= self._n else "inconclusive"
        else:
            verdict = "damaged" if 2 * self._n_declared >= self._n_after_first else "inconclusive"
        extra = {"detection_only": self.n_rotors == 0, "unfamiliar_fraction": unfamiliar, "change": self._stats.change,
                 "from_unfamiliar": self._stats.from_unfamiliar}
        if self._stats.n == 0:
            return Summary(verdict, None, None, None, None, None, None, self.first_detected_s, self._n, frac, **extra)
        cut_sum, sum_std, cut_diff, diff_std = self._stats.cut()
        family = self._stats.best_family
        return Summary(
            verdict,
            self._stats.best_rotor,
            family,
            cut_sum,
            sum_std,
            cut_diff,
            diff_std,
            self.first_detected_s,
            self._n,
            frac,
            None if family is None else self.trained_max_sum_mm.get(family),
            **extra,
        )
