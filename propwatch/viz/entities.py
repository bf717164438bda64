"""The entity hierarchy of a propwatch recording (one place, used by the writer, blueprint, tests).

Everything is on one timeline, :data:`TIMELINE`, in seconds from the flight's start.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from propwatch.flight import SIGNAL_CHANNELS, Stream

TIMELINE = "flight_time"
APPLICATION_ID = "propwatch"

FLIGHT_INFO = "/flight"  # markdown: source, vehicle, label (static)
VERDICT = "/verdict"  # markdown per window: the decision layer's state, then the summary
SIGNALS_ROOT = "/signals"  # raw signals, one entity per sampling: /signals/acc_gyro ... (signal_slots)
SPECTRA_ROOT = "/spectra"  # band spectrum of the current window: /spectra/acc/x ...
ROTOR_LINES = "/spectra/rotor"  # bars at the rotor frequency and its harmonics, in every spectrum view (static)
SPECTROGRAM_IMAGE = "/spectrogram/image"  # band energy over the whole flight (static)
SPECTROGRAM_LABELS = "/spectrogram/labels"  # one labelled box per channel block (static)
SPECTROGRAM_CURSOR = "/spectrogram/cursor"  # vertical line at the current window
SPECTROGRAM_TIME = "/spectrogram/time"  # flight-time labels under the image (static)
SPECTROGRAM_ROTOR = "/spectrogram/rotor"  # ticks beside every block at the rotor frequency and its harmonics (static)
TORQUE_MOMENTS = "/torque_stats/moments"  # per window: TORQUE_STATS of roll, pitch, yaw (12 series, stat-major)
TRIM_HISTORY = "/torque_stats/trim_history"  # the model's trim history less its healthy trim (if it has one)
ESTIMATES_ROOT = "/estimates"
TYPE_PROBS = "/estimates/type"  # P(none), P(sym_asym), P(longitudinal)
ROTOR_PROBS = "/estimates/rotor"  # P(rotor k | damaged), rotor 1 first
CUT_SUM = "/estimates/cut_sum"  # [estimate, running mean - std, running mean + std] mm
CUT_DIFF = "/estimates/cut_diff"
CUT_TRAINED_MAX = "/estimates/cut_trained_max"  # the largest cut sum the model was trained on (mm)
EVENTS = "/events"  # TextLog, damage declared / cleared at WARN level
WORLD = "/world"  # NED, z down
VEHICLE = "/world/vehicle"  # Transform3D: attitude body FRD -> NED, heading taken out (vehicle3d)
ARMS = "/world/vehicle/arms"
NOSE = "/world/vehicle/nose"  # the front: an arrow past the front rotors, labelled
ROTORS = "/world/vehicle/rotors"  # Cylinders3D, coloured by damage probability per window
ROTOR_NUMBERS = "/world/vehicle/rotor_numbers"  # each rotor's number drawn on its disc (static)
ROTOR_LABELS = "/world/vehicle/rotor_labels"  # per window: "1 ccw", the declared one "DAMAGED"
LOCATED = "/world/vehicle/located"  # ring and pin over the declared rotor (empty when healthy)

TORQUE_STATS = ("mean", "variance", "skewness", "kurtosis")


def signal_entity(stream: str) -> str:
    """``/signals/<stream>``."""
    return f"{SIGNALS_ROOT}/{stream}"


@dataclass(frozen=True)
class SignalSlot:
    """Where a raw signal's series are: its entity and its ``width`` columns from ``start``."""

    entity: str
    start: int
    width: int


def signal_slots(streams: Mapping[str, Stream]) -> dict[str, SignalSlot]:
    """The entity of each raw signal (the attitude aside). Signals logged at the same instants
    share one, ``/signals/<names joined by _>`` (``/signals/acc_gyro``), so an instant costs one
    row, one row id and one timestamp for all of them: per-row overhead is most of a recording's
    size. The plots show each signal's columns only."""
    groups: list[list[str]] = []
    for name, stream in streams.items():
        if name == "attitude":
            continue
        group = next((g for g in groups if np.array_equal(streams[g[0]].t, stream.t)), None)
        if group is None:
            groups.append([name])
        else:
            group.append(name)
    slots = {}
    for group in groups:
        start = 0
        for name in group:
            width = streams[name].values.shape[1] if streams[name].values.ndim == 2 else 1
            slots[name] = SignalSlot(signal_entity("_".join(group)), start, width)
            start += width
    return slots


def channel_suffix(channel: str) -> str:
    """``acc_x`` -> ``x``, ``torque_roll`` -> ``roll``, ``thrust`` -> ``thrust``."""
    return channel.split("_", 1)[1] if "_" in channel else channel


def signal_of(channel: str) -> str:
    """The signal a channel belongs to (``acc_x`` -> ``acc``)."""
    for signal, channels in SIGNAL_CHANNELS.items():
        if channel in channels:
            return signal
    raise KeyError(channel)


def spectrum_entity(channel: str) -> str:
    """``/spectra/<signal>/<axis>`` for one channel, e.g. ``/spectra/gyro/z``."""
    return f"{SPECTRA_ROOT}/{signal_of(channel)}/{channel_suffix(channel)}"


def torque_stat_columns(stat: str) -> slice:
    """The roll, pitch and yaw series of one of TORQUE_STATS in TORQUE_MOMENTS' 12."""
    j = TORQUE_STATS.index(stat)
    return slice(3 * j, 3 * j + 3)
