"""The entity hierarchy of a propwatch recording (one place, used by the writer, blueprint, tests).

Everything is on one timeline, :data:`TIMELINE`, in seconds from the flight's start.
"""

from __future__ import annotations

from propwatch.flight import SIGNAL_CHANNELS

TIMELINE = "flight_time"
APPLICATION_ID = "propwatch"

FLIGHT_INFO = "/flight"  # markdown: source, vehicle, label (static)
VERDICT = "/verdict"  # markdown per window: the decision layer's state, then the summary
SIGNALS_ROOT = "/signals"  # raw signals, one entity per stream: /signals/acc ...
SPECTRA_ROOT = "/spectra"  # band spectrum of the current window: /spectra/acc/x ...
SPECTROGRAM_IMAGE = "/spectrogram/image"  # band energy over the whole flight (static)
SPECTROGRAM_LABELS = "/spectrogram/labels"  # one labelled box per channel block (static)
SPECTROGRAM_CURSOR = "/spectrogram/cursor"  # vertical line at the current window
SPECTROGRAM_TIME = "/spectrogram/time"  # flight-time labels under the image (static)
TORQUE_STATS_ROOT = "/torque_stats"  # /torque_stats/mean, variance, skewness, kurtosis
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


def channel_suffix(channel: str) -> str:
    """``acc_x`` -> ``x``, ``torque_roll`` -> ``roll``, ``thrust`` -> ``thrust``."""
    return channel.split("_", 1)[1] if "_" in channel else channel


def signal_of(channel: str) -> str:
    """The signal a channel belongs to (``acc_x`` -> ``acc``)."""
    for signal, channels in SIGNAL_CHANNELS.items():
        if channel in channels:
            return signal
    raise KeyError(channel)


def rotor_line_entity(signal: str) -> str:
    """``/spectra/<signal>/rotor``: bars at the rotor frequency and its harmonic (static)."""
    return f"{SPECTRA_ROOT}/{signal}/rotor"


def spectrum_entity(channel: str) -> str:
    """``/spectra/<signal>/<axis>`` for one channel, e.g. ``/spectra/gyro/z``."""
    return f"{SPECTRA_ROOT}/{signal_of(channel)}/{channel_suffix(channel)}"


def torque_stat_entity(stat: str) -> str:
    """``/torque_stats/<stat>``."""
    return f"{TORQUE_STATS_ROOT}/{stat}"
