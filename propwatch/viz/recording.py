"""Writing a flight and its replay to a Rerun recording (.rrd file and/or a live viewer).

Raw signals, attitude and per-window views are sent in bulk with ``send_columns``; a recording
written to a file goes to a temporary name next to the target and is renamed on ``finish``.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from propwatch.atomic import AtomicFile
from propwatch.errors import InvalidValueError, PropwatchError
from propwatch.flight import SIGNAL_CHANNELS, Flight, Stream
from propwatch.labels import FAMILIES
from propwatch.models.transfer import BY_PARAMETERS, RotorHz, rotor_frequency
from propwatch.paths import check_outputs
from propwatch.viz import entities as ent
from propwatch.viz.arrow import bar_chart_column, scalars_column
from propwatch.viz.blueprint import Moment, default_blueprint
from propwatch.viz.colors import AXIS_RGB, damage_rgb, pack_rgba, rotor_rgb
from propwatch.viz.spectra import (
    RotorLineBlocks,
    band_height,
    band_layout,
    block_label_positions,
    palette_png,
    pixel_rows,
    rotor_harmonics,
    rotor_ticks,
    spectrogram_bounds,
    spectrogram_levels,
    standardised_moments,
    time_ticks,
)
from propwatch.viz.vehicle3d import (
    ROTOR_HEIGHT,
    AttitudeBlocks,
    arm_strips,
    attitude,
    extent,
    heading_free,
    label_positions,
    located_marks,
    number_strokes,
    rotor_centers,
    rotor_labels,
    rotor_radius,
)

if TYPE_CHECKING:
    from propwatch.models.features import FeatureConfig
    from propwatch.replay.events import Estimate, Event, Summary

log = logging.getLogger(__name__)

#: Windows over which the running spread of the cut estimates is taken.
SPREAD_WINDOWS = 16
#: Rerun's default viewer port: --live connects to a viewer there, or spawns one.
VIEWER_PORT = 9876
#: Longest wait for the viewer --live spawns to listen.
SPAWN_TIMEOUT_S = 20.0
#: Longest wait for a live viewer to take the last data at the end of a replay.
LIVE_FLUSH_TIMEOUT_S = 10.0
#: A live viewer gets the spectrogram so far at most this often (wall-clock seconds).
LIVE_SPECTROGRAM_S = 1.0
FAMILY_TITLES = {"none": "none", "sym_asym": "symmetric/asymmetric", "longitudinal": "longitudinal"}
#: Legend names of the damage type series.
_FAMILY_SHORT = {"none": "none", "sym_asym": "sym/asym", "longitudinal": "longit.", "damaged": "damaged (type unknown)"}
#: Spectrogram labels: a dark background, which Rerun gives light text.
_LABEL_RGB = [55, 60, 75]
#: The front arrow and the rotor labels. Rerun draws a label's text in its colour on the theme's
#: panel colour (light grey or dark grey): a blue and a red of relative luminance ~0.2 keep
#: over 3.5:1 contrast on both.
_MARK_RGB = [40, 120, 235]
#: The declared rotor's ring, pin and label.
_DECLARED_RGB = [230, 50, 35]
_FAMILY_RGB = {"none": [46, 204, 113], "sym_asym": [231, 76, 60], "longitudinal": [155, 89, 182], "damaged": [231, 76, 60]}


def has_display() -> bool:
    """False on Linux without X11 or Wayland (a native viewer window cannot open)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_listening(port: int = 9876) -> bool:
    """True when something (a Rerun viewer) accepts connections on localhost:``port``."""
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def rerun_executable() -> str | None:
    """The ``rerun`` viewer next to this Python (a venv's bin/) or on PATH."""
    local = Path(sys.executable).parent / "rerun"
    return str(local) if local.is_file() else shutil.which("rerun")


def spawn_command() -> list[str]:
    """The native viewer --live starts, listening on 127.0.0.1 only (``rr.spawn`` takes no bind
    address, and Rerun's own default is every interface)."""
    exe = rerun_executable() or "rerun"
    return [exe, "--port", str(VIEWER_PORT), "--bind", "127.0.0.1", "--memory-limit", "75%", "--hide-welcome-screen"]


def _spawn_viewer() -> None:
    """Start :func:`spawn_command` detached and wait until it listens."""
    try:
        subprocess.Popen(
            spawn_command(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except FileNotFoundError:
        raise PropwatchError("the Rerun viewer (`rerun`) is not installed: pip install rerun-sdk") from None
    deadline = time.monotonic() + SPAWN_TIMEOUT_S
    while not viewer_listening(VIEWER_PORT):
        if time.monotonic() > deadline:
            raise PropwatchError(f"--live: the Rerun viewer started did not listen on port {VIEWER_PORT} within {SPAWN_TIMEOUT_S:.0f} s")
        time.sleep(0.1)


class FlightRecording:
    """One flight's recording: call :meth:`start`, then :meth:`add_estimates` / :meth:`add_event`
    as the replay goes, then :meth:`finish` (or :meth:`abort`).

    ``path``: write an .rrd there (atomically); ``live``: spawn a viewer, or connect to the one
    already listening on Rerun's default port, and stream to it. ``application_id``: Rerun keeps
    one active blueprint per application, so recordings that open at different moments in one
    viewer need different ones.
    """

    def __init__(
        self, path: str | os.PathLike[str] | None = None, live: bool = False, name: str | None = None,
        application_id: str = ent.APPLICATION_ID,
    ) -> None:
        if path is None and not live:
            raise InvalidValueError("a Rerun recording needs a file path or live=True")
        self.path = Path(path) if path is not None else None
        check_outputs([self.path])
        self.live = live
        self.name = name
        self.application_id = application_id
        self.rec: rr.RecordingStream | None = None
        self._out: AtomicFile | None = None
        self._config: FeatureConfig | None = None
        self._trim_history = False
        self._energies: list[np.ndarray] = []
        self._window_t: list[np.ndarray] = []
        self._spread = {"sum": deque(maxlen=SPREAD_WINDOWS), "diff": deque(maxlen=SPREAD_WINDOWS)}
        self._n_rotors = 0
        self._centers = np.zeros((0, 3))
        self._radius = 0.0
        self._labels: list[str] = []
        self._band_height = 1.0
        self._t_last = 0.0
        self._declared: int | None = None  # 0-based rotor declared damaged by the decision layer
        self._layout: dict = {}
        self._slots: dict[str, ent.SignalSlot] = {}
        self._groups: dict[str, list[str]] = {}  # entity -> the signals it holds, from the slots
        self._span = (0.0, 0.0)
        self._first_declared: float | None = None
        self._declared_family: str | None = None
        self._classes: tuple[str, ...] = FAMILIES  # the type_probs of the model's estimates
        self._damage_on = False  # between a damage_declared and a damage_cleared event
        self._rotor = RotorHz(None, "unknown")
        self._cut_max: float | None = None
        self._expected_windows = 0  # the windows the flight gives, known at start
        # rows of the raw signals and attitude of a whole flight not sent yet: they go as the
        # replay's clock reaches them, so a file's chunks are written as the replay goes
        self._unsent: list[_Rows] = []
        # a flight that comes block by block (start's span): its rotor line and attitude so far
        self._blocks: RotorLineBlocks | None = None
        self._attitude: AttitudeBlocks | None = None
        self._flight: Flight | None = None  # the flight (its first block when streamed) for the info panel
        self._spectrogram_sent = 0.0  # monotonic time a live viewer last got the spectrogram

    # ---- lifecycle ----------------------------------------------------------------------------
    def start(
        self, flight: Flight, config: FeatureConfig | None = None, trim_history: bool = False,
        cut_max_mm: float | None = None, classes: tuple[str, ...] = FAMILIES,
        span: tuple[float, float] | None = None,
    ) -> None:
        """Open the outputs, send everything known before the first window: flight info, raw
        signals, the vehicle and its attitude (and to a live viewer the blueprint; a file gets
        it at :meth:`finish`, when the moment to open at is known). On failure nothing is left.
        ``trim_history``: the model has one (its estimates carry it), shown beside the torque
        statistics; ``cut_max_mm``: the largest cut sum the model was trained on; ``classes``: the
        estimates' type classes (``none``, ``damaged`` for a healthy-only model: no rotor stage).

        ``span``: the flight's first and last time when it comes block by block (a file only):
        ``flight`` is then its first block, which gives the streams, vehicle and label, and every
        block, the first included, comes through :meth:`add_samples`; the rotor frequency, found
        over the whole flight, is sent at :meth:`finish`."""
        if span is not None and self.live:
            raise InvalidValueError("a live viewer needs the whole flight at the start (span is for a file)")
        self._config = config
        self._classes = tuple(classes)
        self._trim_history = trim_history and config is not None
        self._span = (flight.t_start, flight.t_end) if span is None else (float(span[0]), float(span[1]))
        self._flight = flight
        self._slots = ent.signal_slots(flight.streams())
        self._groups = {}
        for name, slot in self._slots.items():
            self._groups.setdefault(slot.entity, []).append(name)
        # the rotor frequency the spectra mark, as calibrate measures it: the flight's 1/rev line
        # (near the parameters' hover speed, or the clearest line without parameters), else the
        # parameters' hover speed, else none
        if span is None:
            self._rotor = rotor_frequency([flight], flight.vehicle)
        else:
            rates = {n: st.nominal_rate_hz for n, st in flight.streams().items()}
            self._blocks = RotorLineBlocks(flight.vehicle, rates)
            self._attitude = AttitudeBlocks(rates, self._span)
        self._layout = {
            "signals": self._slots,
            "spectra": config.streams if config is not None else (),
            "estimates": config is not None,
            "trim_history": self._trim_history,
            "rotor_hz": self._rotor.hz,
            "cut_max_mm": cut_max_mm,
            "n_rotors": flight.vehicle.n_rotors,
            "band_range": (config.bands[0][0], config.bands[-1][1]) if config is not None else None,
            "vehicle_extent": extent(flight.vehicle),
        }
        rec = rr.RecordingStream(self.application_id, recording_id=uuid.uuid4())
        rec.set_log_time_enabled(False)  # one timeline: flight seconds
        rec.set_log_tick_enabled(False)
        live = self._live_sink(rec) if self.live else None
        try:
            sinks: list[rr.LogSinkLike] = [live] if live is not None else []
            if self.path is not None:
                self._out = AtomicFile(self.path)
                sinks.append(rr.FileSink(self._out.tmp))
            rr.set_sinks(*sinks, recording=rec)
            self.rec = rec
            if self.name:
                rec.send_recording_name(self.name)
            if self._blocks is None:
                self._log_info(flight)
            self._log_start_event(flight)
            self._log_signals(flight)
            self._log_vehicle(flight)
            self._t_last = self._span[0]
            if config is not None:
                # the spectrogram's vertical scale is fixed now, from the windows the flight gives
                duration = self._span[1] - self._span[0]
                windows = max(1, int((duration * config.fs - config.window) // config.stride) + 1)
                self._expected_windows = windows
                self._band_height = band_height(windows, len(config.channels), config.n_bands)
                self._log_static_views(config, self._rotor.hz, cut_max_mm)
                if self.live:  # the frame the spectrogram grows into
                    ends = self._span[0] + (config.window + config.stride * np.arange(windows)) / config.fs
                    self._log_spectrogram_frame(ends)
            if self.live:  # a file gets its blueprint at finish, when the moment to open at is known
                rec.send_blueprint(default_blueprint(**self._layout), make_active=True, make_default=True)
        except BaseException:
            self.abort()
            raise

    @staticmethod
    def _live_sink(rec: rr.RecordingStream) -> rr.GrpcSink:
        """Connect to the viewer on VIEWER_PORT, spawning one first when none is listening."""
        if not viewer_listening(VIEWER_PORT):
            if not has_display():
                raise PropwatchError(
                    f"--live: no Rerun viewer is listening on port {VIEWER_PORT} and there is no display "
                    "to open one on (DISPLAY and WAYLAND_DISPLAY are unset): start one with "
                    "`rerun --web-viewer`, or write a file with --rrd and open it elsewhere"
                )
            _spawn_viewer()
        return rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy")

    def add_samples(self, block: Mapping[str, Stream]) -> None:
        """Send one block of a flight started with a span (stream name -> Stream, in log-time
        order): its raw signals and attitude rows."""
        rec = self._require()
        if self._blocks is None or self._attitude is None:
            raise PropwatchError("add_samples is for a recording started with a span (a flight that comes block by block)")
        self._blocks.push(block)
        for path, group in self._groups.items():
            lead = block.get(group[0])
            if lead is None or len(lead) == 0:
                continue
            # signals that shared their instants in the first block share an entity: one that
            # strays is put on the first's instants
            values = np.column_stack([_on_times(block.get(name), lead.t, self._slots[name].width) for name in group])
            rec.send_columns(path, indexes=[rr.TimeColumn(ent.TIMELINE, duration=lead.t)], columns=[scalars_column(values)])
        t, q = self._attitude.push(block)
        if len(t):
            rec.send_columns(
                ent.VEHICLE, indexes=[rr.TimeColumn(ent.TIMELINE, duration=t)],
                columns=rr.Transform3D.columns(quaternion=heading_free(q)),
            )

    def finish(self, summary: Summary | None = None) -> Path | None:
        """Write what is left (spectrogram, summary), close, and move the file into place."""
        rec = self._require()
        self._send_rows(math.inf)
        if self._blocks is not None and self._flight is not None:
            # a flight that came block by block: its rotor frequency is known now
            self._rotor = self._blocks.result()
            self._layout["rotor_hz"] = self._rotor.hz
            self._log_info(self._flight)
            if self._config is not None:
                self._log_rotor_lines(self._config.bands, self._rotor.hz)
        if summary is not None:
            rec.set_time(ent.TIMELINE, duration=self._t_last)
            rec.log(ent.EVENTS, rr.TextLog(f"summary: {summary.sentence()}", level=rr.TextLogLevel.INFO), static=False)
            rec.log(ent.VERDICT, _markdown(f"**Verdict over the flight:** {summary.sentence()}"))
        if self._energies:
            self._log_spectrogram_image(static=True)
            self._log_spectrogram_frame(np.concatenate(self._window_t))
        rec.send_blueprint(default_blueprint(**self._layout, moment=self.moment()), make_active=True, make_default=True)
        # a live viewer that went away must not hang the end of a replay
        rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT_S if self.live else 1e38)
        rec.disconnect()
        self.rec = None
        if self._out is not None and self.path is not None:
            self._out.commit()
            self._out = None
            log.info("wrote %s", self.path)
            return self.path
        return None

    def moment(self) -> Moment:
        """Where the viewer opens: the first damage declared (with a rotor or not), else the
        flight's middle."""
        t0, t1 = self._span
        return Moment(t0, t1, self._first_declared if self._first_declared is not None else (t0 + t1) / 2)

    def abort(self) -> None:
        """Drop the recording and its temporary file."""
        if self.rec is not None:
            self.rec.disconnect()
            self.rec = None
        if self._out is not None:
            self._out.discard()
            self._out = None

    def _require(self) -> rr.RecordingStream:
        if self.rec is None:
            raise PropwatchError("the Rerun recording is not started (call start first) or already finished")
        return self.rec

    # ---- before the first window -----------------------------------------------------------------
    def _names(self, flight: Flight) -> tuple[str, str]:
        """What the flight is called (its path, else the recording's name) and its label."""
        return flight.source.path or self.name or "(in memory)", str(flight.label) if flight.label is not None else "unknown"

    def _log_info(self, flight: Flight) -> None:
        rec = self._require()
        what, label = self._names(flight)
        lines = [
            f"**source** {what} ({flight.source.format or 'unknown format'})",
            f"**vehicle** {flight.vehicle.name}, {flight.vehicle.n_rotors} rotors",
            f"**label** {label}",
            f"**duration** {self._span[1] - self._span[0]:.1f} s",
        ]
        if self._rotor.hz:
            lines.append(f"**rotor 1/rev** {self._rotor.hz:.1f} Hz ({rotor_source(self._rotor, flight.vehicle.hover_rotor_hz)})")
        lines += [f"**warning** {w}" for w in flight.warnings]
        rec.log(ent.FLIGHT_INFO, rr.TextDocument("\n\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)

    def _log_start_event(self, flight: Flight) -> None:
        """The event log's first line: the flight, its vehicle and label."""
        rec = self._require()
        what, label = self._names(flight)
        rec.set_time(ent.TIMELINE, duration=self._span[0])
        rec.log(
            ent.EVENTS,
            rr.TextLog(f"flight {what}: {flight.vehicle.name}, label {label}", level=rr.TextLogLevel.INFO),
        )

    def _log_signals(self, flight: Flight) -> None:
        """Raw signals, those logged at the same instants in one entity (``ent.signal_slots``)."""
        rec = self._require()
        streams = flight.streams()
        for path, group in self._groups.items():
            names: list[str] = []
            colors = []
            for name in group:
                if name == "motors":
                    n = streams[name].values.shape[1]
                    names += [f"motor {k + 1}" for k in range(n)]
                    colors.append(rotor_rgb(n))
                else:
                    axes = [ent.channel_suffix(c) for c in SIGNAL_CHANNELS[name]]
                    names += axes
                    colors.append(AXIS_RGB[: len(axes)] if len(axes) > 1 else np.array([[235, 235, 235]], np.uint8))
            rec.log(path, rr.SeriesLines(names=names, colors=np.concatenate(colors), widths=1.0), static=True)
            if self._blocks is not None:  # the rows come through add_samples
                continue
            values = np.column_stack([streams[name].values for name in group])
            self._unsent.append(_Rows(path, streams[group[0]].t, lambda a, b, v=values: [scalars_column(v[a:b])]))

    def _log_vehicle(self, flight: Flight) -> None:
        rec = self._require()
        v = flight.vehicle
        self._n_rotors = v.n_rotors
        self._centers = rotor_centers(v)
        self._radius = rotor_radius(v)
        self._labels = rotor_labels(v)
        size = extent(v)
        rec.log(ent.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        rec.log(ent.ARMS, rr.LineStrips3D(arm_strips(v), radii=0.02 * size, colors=[150, 150, 160]), static=True)
        front = float(np.max(v.rotor_xy[:, 0])) + self._radius + 0.15 * size
        rec.log(
            ent.NOSE,
            rr.Arrows3D(vectors=[[front, 0.0, 0.0]], origins=[[0.0, 0.0, -ROTOR_HEIGHT]], colors=_MARK_RGB,
                        labels=["FRONT"], radii=0.025 * size, show_labels=True),
            static=True,
        )
        rec.log(ent.ROTOR_NUMBERS, rr.LineStrips3D(number_strokes(v), radii=0.06 * self._radius, colors=[20, 20, 28]), static=True)
        # Colours and labels change per window: they must not be static (static data hides
        # temporal data of the same component), so the healthy look is logged at the start.
        rec.log(
            ent.ROTORS,
            rr.Cylinders3D.from_fields(
                lengths=np.full(v.n_rotors, 0.008), radii=np.full(v.n_rotors, self._radius), centers=self._centers,
            ),
            static=True,
        )
        rec.log(
            ent.ROTOR_LABELS,
            rr.Points3D.from_fields(positions=label_positions(v), radii=0.002 * size, show_labels=True),
            static=True,
        )
        rec.set_time(ent.TIMELINE, duration=flight.t_start)
        rec.log(ent.ROTORS, rr.Cylinders3D.from_fields(colors=np.tile(damage_rgb(np.zeros(1)), (v.n_rotors, 1))))
        self._log_declared(flight.t_start)
        if self._attitude is not None:  # the rows come through add_samples
            if self._attitude.stream is None:
                t, q = self._attitude.level()
                self._unsent.append(_Rows(ent.VEHICLE, t, lambda a, b: rr.Transform3D.columns(quaternion=q[a:b])))
            log.debug("attitude from %s, block by block", self._attitude.origin)
            return
        t, q, origin = attitude(flight)
        q = heading_free(q)
        self._unsent.append(_Rows(ent.VEHICLE, t, lambda a, b: rr.Transform3D.columns(quaternion=q[a:b])))
        log.debug("attitude from %s, %d samples", origin, len(t))

    def _send_rows(self, until: float) -> None:
        """Send the raw signals' and attitude's rows up to flight time ``until``."""
        rec = self._require()
        for rows in self._unsent:
            end = int(np.searchsorted(rows.t, until, side="right"))
            if end > rows.sent:
                rec.send_columns(
                    rows.path, indexes=[rr.TimeColumn(ent.TIMELINE, duration=rows.t[rows.sent : end])],
                    columns=rows.columns(rows.sent, end),
                )
                rows.sent = end

    def _log_static_views(self, config: FeatureConfig, rotor_hz: float | None, cut_max_mm: float | None) -> None:
        rec = self._require()
        rec.log(
            ent.TYPE_PROBS,
            rr.SeriesLines(
                names=[_FAMILY_SHORT[f] for f in self._classes], colors=[_FAMILY_RGB[f] for f in self._classes], widths=2.0
            ),
            static=True,
        )
        rec.log(
            ent.ROTOR_PROBS,
            rr.SeriesLines(names=[f"rotor {k + 1}" for k in range(self._n_rotors)], colors=rotor_rgb(self._n_rotors), widths=2.0),
            static=True,
        )
        rec.log(ent.VERDICT, rr.TextDocument.from_fields(media_type=rr.MediaType.MARKDOWN), static=True)
        rec.set_time(ent.TIMELINE, duration=self._span[0])
        first = self._span[0] + config.window / config.fs
        rec.log(ent.VERDICT, _markdown(f"**no estimate yet**: the first window ends at {first:.1f} s"))
        rec.log(ent.SPECTROGRAM_CURSOR, rr.LineStrips2D.from_fields(colors=[255, 255, 255], radii=0.6), static=True)
        if cut_max_mm is not None:
            rec.log(ent.CUT_TRAINED_MAX, rr.SeriesLines(names=["trained max"], colors=[[150, 150, 150]], widths=1.0), static=True)
            self._cut_max = cut_max_mm
            self._log_trained_max(self._span[0])
        for path, what, color in ((ent.CUT_SUM, "cut sum", [230, 126, 34]), (ent.CUT_DIFF, "cut difference", [52, 152, 219])):
            rec.log(
                path,
                rr.SeriesLines(names=[what, f"{what} -1σ", f"{what} +1σ"], colors=[color, color, color], widths=[2.0, 0.5, 0.5]),
                static=True,
            )
        if self._blocks is None:  # else at finish, when the rotor frequency is known
            self._log_rotor_lines(config.bands, rotor_hz)
        if config.has_torque:
            rec.log(ent.TORQUE_MOMENTS, _torque_lines(len(ent.TORQUE_STATS)), static=True)
        if self._trim_history:
            rec.log(ent.TRIM_HISTORY, _torque_lines(), static=True)
        for signal in config.streams:
            channels = [c for c in config.channels if c in SIGNAL_CHANNELS[signal]]
            abscissas, width = band_layout(config.bands, len(channels))
            for k, (c, x) in enumerate(zip(channels, abscissas)):
                # BarChart.from_fields cannot set the abscissa without values (its values
                # converter fails on None in 0.41), so the static components go in as batches.
                rec.log(
                    ent.spectrum_entity(c),
                    [
                        rr.components.TensorDataBatch(rr.encodings.TensorData(array=x.astype(np.float32))).described(
                            rr.BarChart.descriptor_abscissa()
                        ),
                        rr.components.LengthBatch([width]).described(rr.BarChart.descriptor_widths()),
                        rr.components.ColorBatch([AXIS_RGB[k % 3]]).described(rr.BarChart.descriptor_color()),
                    ],
                    static=True,
                )

    def _log_trained_max(self, t: float) -> None:
        """The trained-max line's point at ``t``: the line runs from the flight's start to the
        newest window, not to the flight's end, so a live viewer following the newest data is
        not taken to the end of the flight."""
        if self._cut_max is not None:
            rec = self._require()
            rec.set_time(ent.TIMELINE, duration=t)
            rec.log(ent.CUT_TRAINED_MAX, rr.Scalars(self._cut_max))

    def _log_rotor_lines(self, bands: tuple[tuple[float, float], ...], rotor_hz: float | None) -> None:
        """Thin white bars at the rotor's 1/rev (full height) and its harmonics (lower), where
        they fall inside the bands: one entity that every spectrum view shows. Empty bars at the
        bands' ends hold the frequency axis on the bands before the first window's bars come."""
        lines = rotor_harmonics(rotor_hz, bands)
        if len(lines) == 0:
            return
        heights = np.concatenate([[0.0, 1.0], np.full(len(lines) - 1, 0.6), [0.0]]).astype(np.float32)
        at = np.concatenate([[bands[0][0]], lines, [bands[-1][1]]]).astype(np.float32)
        self._require().log(
            ent.ROTOR_LINES, rr.BarChart(heights, abscissa=at, widths=[0.4], color=[255, 255, 255]), static=True
        )

    # ---- per window ---------------------------------------------------------------------------
    def add_estimates(self, estimates: Sequence[Estimate]) -> None:
        """Send a batch of consecutive estimates (one row per window in every per-window view)."""
        if not estimates:
            return
        rec = self._require()
        t = np.array([e.t for e in estimates], dtype=np.float64)
        self._t_last = float(t[-1])
        self._window_t.append(t)
        self._send_rows(self._t_last)
        index = [rr.TimeColumn(ent.TIMELINE, duration=t)]
        type_probs = np.array([[e.type_probs[f] for f in self._classes] for e in estimates], dtype=np.float64)
        rec.send_columns(ent.TYPE_PROBS, indexes=index, columns=rr.Scalars.columns(scalars=type_probs))
        if estimates[0].rotor_probs:
            rotor_probs = np.array([e.rotor_probs for e in estimates], dtype=np.float64)
            rec.send_columns(ent.ROTOR_PROBS, indexes=index, columns=rr.Scalars.columns(scalars=rotor_probs))
        else:  # a healthy-only model: every rotor takes P(damage), as the damage could be on any
            rotor_probs = np.repeat(type_probs[:, 1:2], self._n_rotors, axis=1)
        spread = {}
        for path, key, attr in ((ent.CUT_SUM, "sum", "cut_sum_mm"), (ent.CUT_DIFF, "diff", "cut_diff_mm")):
            values = self._with_spread(np.array([getattr(e, attr) for e in estimates], dtype=np.float64), key)
            rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values))
            spread[key] = values
        texts = [self._verdict_text(e, spread["sum"][i], spread["diff"][i]) for i, e in enumerate(estimates)]
        rec.send_columns(ent.VERDICT, indexes=index, columns=rr.TextDocument.columns(text=texts))
        if self._trim_history and estimates[0].trim is not None:
            trim = np.array([e.trim for e in estimates], dtype=np.float64)
            rec.send_columns(ent.TRIM_HISTORY, indexes=index, columns=[scalars_column(trim)])
        self._log_trained_max(self._t_last)
        self._log_rotors(index, rotor_probs)
        self._log_windows(index, np.array([e.index for e in estimates]), np.stack([e.features for e in estimates]))
        if self.live and self._energies and time.monotonic() - self._spectrogram_sent >= LIVE_SPECTROGRAM_S:
            self._log_spectrogram_image(static=False)
            self._spectrogram_sent = time.monotonic()

    def add_event(self, e: Event) -> None:
        """One damage declared / cleared line in the event log, at warning level; the declared
        rotor is ringed from this window on (until the damage is cleared)."""
        rec = self._require()
        self._send_rows(e.t)
        rec.set_time(ent.TIMELINE, duration=e.t)
        rec.log(ent.EVENTS, rr.TextLog(event_text(e), level=rr.TextLogLevel.WARN))
        rec.log(ent.VERDICT, _markdown(f"**{event_text(e)}** at {e.t:.1f} s"))
        self._damage_on = e.event == "damage_declared"
        declared = e.rotor - 1 if e.event == "damage_declared" and e.rotor is not None else None
        if self._damage_on and self._first_declared is None:  # with or without a rotor
            self._first_declared = e.t
        self._declared_family = e.family if declared is not None else None
        if declared != self._declared:
            self._declared = declared
            self._log_declared(e.t)

    def _verdict_text(self, e: Estimate, cut_sum: np.ndarray, cut_diff: np.ndarray) -> str:
        """Markdown of the state at one window: healthy, or the declared rotor, family and cuts
        (estimate and running mean ± std, ``[estimate, mean - std, mean + std]`` rows), or a damage
        declared without them (a healthy-only model, or unfamiliar windows)."""
        p = f"P(damage) {e.damage_prob:.2f}"
        if e.unfamiliar:
            p += "; **unfamiliar** window: unlike the model's training flights" + (f" ({e.change})" if e.change else "")
        if e.detection_only:
            if not self._damage_on:
                return f"**healthy**: no damage declared at {e.t:.1f} s\n\n{p}"
            where = f"\n\nlargest change: {e.change}" if e.change else ""
            return (f"**DAMAGE DECLARED** at {e.t:.1f} s (a healthy-only model: type, size and rotor not available)"
                    f"{where}\n\n{p}")
        if self._declared is None and self._damage_on:  # declared on unfamiliar windows, which do not vote
            return (f"**DAMAGE DECLARED** at {e.t:.1f} s (rotor, type and size not given: the windows are unlike "
                    f"the model's training flights)\n\n{p}")
        if self._declared is None:
            return f"**healthy**: no damage declared at {e.t:.1f} s\n\n{p}, most likely rotor {e.rotor}"
        family = FAMILY_TITLES.get(self._declared_family or "", self._declared_family or "damage")
        cuts = [f"{what} {_mm(row)}" for what, row in (("cut sum", cut_sum), ("difference", cut_diff)) if not math.isnan(row[0])]
        return f"**DAMAGE DECLARED on rotor {self._declared + 1}** ({family}) at {e.t:.1f} s\n\n{', '.join(cuts)}\n\n{p}"

    def _with_spread(self, values: np.ndarray, key: str) -> np.ndarray:
        """(W, 3): the estimate and the running mean -/+ std of the last SPREAD_WINDOWS finite
        estimates (NaN where the estimate is NaN)."""
        window = self._spread[key]
        out = np.full((len(values), 3), np.nan)
        for i, v in enumerate(values):
            out[i, 0] = v
            if math.isnan(v):
                continue
            window.append(float(v))
            m, s = float(np.mean(window)), float(np.std(window))
            out[i, 1:] = (m - s, m + s)
        return out

    def _log_rotors(self, index: list[rr.TimeColumn], rotor_probs: np.ndarray) -> None:
        """Rotor colours from each window's P(rotor k damaged) (they sum to P(damage))."""
        w, n = rotor_probs.shape
        self._require().send_columns(
            ent.ROTORS,
            indexes=index,
            columns=[
                rr.ComponentColumn(
                    rr.Cylinders3D.descriptor_colors(), rr.components.ColorBatch(pack_rgba(damage_rgb(rotor_probs)).ravel()),
                    lengths=np.full(w, n),
                ),
            ],
        )

    def _log_declared(self, t: float) -> None:
        """From ``t`` on: the rotor labels, and the declared rotor (if any) ringed, pinned and
        labelled DAMAGED in red. They change only at the decision layer's events, so they are
        logged there, not per window."""
        rec = self._require()
        rec.set_time(ent.TIMELINE, duration=t)
        declared = self._declared
        labels = list(self._labels)
        colors = [_MARK_RGB] * len(labels)
        if declared is not None:
            labels[declared] = f"{labels[declared]} DAMAGED"
            colors[declared] = _DECLARED_RGB
        rec.log(ent.ROTOR_LABELS, rr.Points3D.from_fields(labels=labels, colors=colors))
        if declared is None:
            rec.log(ent.LOCATED, rr.LineStrips3D.from_fields(strips=[]))
            return
        marks = located_marks(self._centers[declared], self._radius)
        rec.log(ent.LOCATED, rr.LineStrips3D(marks, colors=[_DECLARED_RGB] * len(marks), radii=0.06 * self._radius))

    def _log_windows(self, index: list[rr.TimeColumn], window_index: np.ndarray, features: np.ndarray) -> None:
        """Band spectra, torque statistics and the spectrogram cursor of each window."""
        config = self._config
        if config is None:
            return
        rec = self._require()
        energies = config.band_energies(features).astype(np.float32)  # (W, n_bands, C)
        self._energies.append(energies)
        for k, c in enumerate(config.channels):
            rec.send_columns(ent.spectrum_entity(c), indexes=index, columns=[bar_chart_column(energies[:, :, k])])
        stats = config.torque_stats(features)
        if stats is not None:
            moments = standardised_moments(stats)  # (W, 3 axes, 4)
            # one entity, stat-major: one row id and timestamp per window for all twelve series
            columns = moments.transpose(0, 2, 1).reshape(len(moments), -1)
            rec.send_columns(ent.TORQUE_MOMENTS, indexes=index, columns=[scalars_column(columns)])
        top = pixel_rows(len(config.channels), config.n_bands) * self._band_height
        x = window_index.astype(np.float32) + 0.5
        strips = [np.array([[xi, 0.0], [xi, top]]) for xi in x]
        rec.send_columns(ent.SPECTROGRAM_CURSOR, indexes=index, columns=rr.LineStrips2D.columns(strips=strips))

    def _log_spectrogram_image(self, static: bool) -> None:
        """The spectrogram of the windows so far: static at the end, at the replay's clock while
        a live viewer watches it grow (the static one then hides those)."""
        rec = self._require()
        # a live viewer's images keep one size, the flight's whole (a file gets one image)
        levels, step = spectrogram_levels(np.concatenate(self._energies), self._expected_windows if self.live else None)
        if not static:
            rec.set_time(ent.TIMELINE, duration=self._t_last)
        rec.log(ent.SPECTROGRAM_IMAGE, rr.EncodedImage(contents=palette_png(levels), media_type="image/png"), static=static)
        rec.log(ent.SPECTROGRAM_IMAGE, rr.Transform3D(scale=[float(step), self._band_height, 1.0]), static=static)

    def _log_spectrogram_frame(self, window_t: np.ndarray) -> None:
        """Around the spectrogram of windows ending at ``window_t``: channel labels at the left,
        flight times under it, ticks at its right at the rotor frequency and its harmonics, and
        the view bounds that hold them (the bands' range is in the view's title)."""
        config = self._config
        assert config is not None
        rec = self._require()
        n, c = len(window_t), len(config.channels)
        height = pixel_rows(c, config.n_bands) * self._band_height
        labelled = {"colors": _LABEL_RGB, "radii": 0.5, "show_labels": True}
        rec.log(
            ent.SPECTROGRAM_LABELS,
            rr.Points2D(block_label_positions(c, config.n_bands, self._band_height, n), labels=list(config.channels), **labelled),
            static=True,
        )
        ticks = rotor_ticks(c, config.bands, self._band_height, n, rotor_harmonics(self._rotor.hz, config.bands))
        if ticks:
            rec.log(ent.SPECTROGRAM_ROTOR, rr.LineStrips2D(ticks, colors=[255, 255, 255], radii=1.2 * self._band_height), static=True)
        x, labels = time_ticks(window_t)
        rec.log(
            ent.SPECTROGRAM_TIME,
            rr.Points2D(np.column_stack([x, np.full(len(x), 1.04 * height)]), labels=labels, **labelled),
            static=True,
        )
        self._layout["spectrogram_bounds"] = spectrogram_bounds(n, height)


class _Rows:
    """One entity's rows (times ``t``; ``columns(a, b)`` the send_columns columns of rows a..b)
    and how many of them are sent."""

    def __init__(self, path: str, t: np.ndarray, columns: Callable[[int, int], Any]) -> None:
        self.path = path
        self.t = np.asarray(t, dtype=np.float64)
        self.columns = columns
        self.sent = 0


def _on_times(stream: Stream | None, t: np.ndarray, width: int) -> np.ndarray:
    """(len(t), width) values of ``stream`` at ``t``: its own where its instants are ``t``,
    interpolated where they are not, NaN where the block lacks it."""
    if stream is None or len(stream) == 0:
        return np.full((len(t), width), np.nan)
    values = stream.values.reshape(len(stream), -1)
    if np.array_equal(stream.t, t):
        return values
    return stream.interp(t).reshape(len(t), -1)


def rotor_source(rotor: RotorHz, parameters_hz: float | None) -> str:
    """How the marked rotor frequency was found, for the flight panel."""
    if rotor.how == BY_PARAMETERS:
        return "the vehicle parameters' hover speed: the IMU shows no clear line near it"
    if parameters_hz:
        return "measured: the flight's 1/rev line near the parameters' hover speed"
    return "measured: the flight's clearest line; the vehicle has no rotor parameters to check it against"


def _markdown(text: str) -> rr.TextDocument:
    """The text of a markdown document whose media type is logged once, static."""
    return rr.TextDocument.from_fields(text=text)


def _torque_lines(repeat: int = 1) -> rr.SeriesLines:
    """Roll red, pitch green, yaw blue (``repeat`` times over, for several statistics)."""
    names = [ent.channel_suffix(c) for c in SIGNAL_CHANNELS["torque"]]
    return rr.SeriesLines(names=names * repeat, colors=np.tile(AXIS_RGB, (repeat, 1)))


def _mm(row: np.ndarray) -> str:
    """``14.8 mm (12.9 ± 1.9)``: a window's estimate and the running mean ± std."""
    est, lo, hi = (float(v) for v in row)
    return f"{est:.1f} mm ({(lo + hi) / 2:.1f} ± {(hi - lo) / 2:.1f})"


def event_text(e: Event) -> str:
    """``DAMAGE DECLARED on rotor 1 (symmetric/asymmetric): cut sum 14.8 mm, difference 9.9 mm``."""
    what = "DAMAGE DECLARED" if e.event == "damage_declared" else "damage cleared"
    parts = [what]
    if e.rotor is not None:
        parts.append(f"on rotor {e.rotor}")
    if e.family is not None:
        parts.append(f"({FAMILY_TITLES.get(e.family, e.family)})")
    text = " ".join(parts)
    cuts = []
    if e.cut_sum_mm is not None and not math.isnan(e.cut_sum_mm):
        cuts.append(f"cut sum {e.cut_sum_mm:.1f} mm")
    if e.cut_diff_mm is not None and not math.isnan(e.cut_diff_mm):
        cuts.append(f"difference {e.cut_diff_mm:.1f} mm")
    return f"{text}: {', '.join(cuts)}" if cuts else text
