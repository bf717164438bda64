"""The default blueprint: everything a flight-test engineer looks at, laid out on open.

Left: the 3D vehicle (rotors coloured by damage probability, seen from behind with the front
up) over the verdict, the flight's description and the event log. Middle: the per-window
estimates (damage type, rotor, cut size) over the spectrogram. Right: the raw signals, the band
spectrum of the current window and the torque statistics.

Rerun 0.41's time panel blueprint has no time cursor (and its web viewer ignores a ``#when=``
fragment on a proxy URL). A recording that knows its moment (the first damage declared, else the
flight's middle) opens playing fast enough to reach it in about OPEN_S seconds, on a loop of
MOMENT_LOOP_S flight seconds from it: the cursor then stays at the moment until the user pauses
or seeks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import rerun as rr
import rerun.blueprint as rrb
from rerun.blueprint.components import AbsoluteTimeRange
from rerun.encodings import TimeInt

from propwatch.viz import entities as ent
from propwatch.viz.colors import rotor_color_key

#: Longest titles that show whole at 1600 px wide: a cell of the right-hand grids, a middle plot.
#: The titles name the series' colours, so no legend covers data.
GRID_TITLE_CHARS = 32
PLOT_TITLE_CHARS = 50
_SIGNAL_TITLES = {
    "acc": "Acc m/s²: x red y green z blue",
    "gyro": "Gyro rad/s: x red y green z blue",
    "torque": "Torque cmd: r red p green y blue",
    "thrust": "Thrust command",
    "motors": "Thrust white, motors by rotor",
}
_SPECTRUM_TITLES = {"acc": "Acc", "gyro": "Gyro", "torque": "Torque", "thrust": "Thrust"}
#: Raw signals show the last seconds before the time cursor, where the vibration is visible.
RAW_WINDOW_S = 2.0
#: Flight seconds of the loop the viewer settles in, from the moment (about two windows)...
MOMENT_LOOP_S = 0.3
#: ... and the wall-clock seconds it takes to play from the flight's start to the moment.
OPEN_S = 3.0
#: The 3D camera, in units of the vehicle's half span: straight behind and above it (NED: up is
#: -z). The vehicle is drawn without its heading, so from here the front is always up the screen.
EYE_BEHIND = (-1.9, 0.0, -1.5)
VEHICLE_TITLE = "Vehicle, front up (heading held): rotor colour = P(damaged)"
#: Probability axes; their series' colours are named in the titles, so no legend covers data.
PROB_AXIS = (-0.02, 1.05)


@dataclass(frozen=True)
class Moment:
    """Where the recording opens: the flight's span (s) and the time of interest within it."""

    t_start: float
    t_end: float
    t: float

    @property
    def speed(self) -> float:
        """Playback speed that reaches ``t`` from the start in about OPEN_S (at least real time)."""
        return max(1.0, (self.t - self.t_start) / OPEN_S)


def default_blueprint(
    signals: Mapping[str, ent.SignalSlot],
    spectra: Sequence[str] = (),
    estimates: bool = True,
    trim_history: bool = False,
    moment: Moment | None = None,
    rotor_hz: float | None = None,
    cut_max_mm: float | None = None,
    n_rotors: int = 4,
    spectrogram_bounds: tuple[tuple[float, float], tuple[float, float]] | None = None,
    vehicle_extent: float = 0.35,
    band_range: tuple[float, float] | None = None,
) -> rrb.Blueprint:
    """The layout for a recording of the raw ``signals`` (where each one's series are), band spectra of the
    ``spectra`` signals, the detector's views when ``estimates`` is true, and beside the torque
    statistics the trim history when ``trim_history`` is true. With ``moment`` the viewer opens
    there and the estimate plots span the whole flight; without, it follows the newest data.
    ``rotor_hz`` (the vehicle's hover 1/rev) is named in the spectra's titles; ``cut_max_mm``
    (the largest trained cut sum) bounds the cut axis; ``n_rotors`` names the rotor colours;
    ``spectrogram_bounds`` (x and y ranges) frame the spectrogram with its labels;
    ``vehicle_extent`` (half the vehicle's span, m) places the 3D camera; ``band_range`` (Hz, the
    lowest band's foot and the highest band's top) is named in the spectrogram's title."""
    raw = _raw_views(signals)
    vehicle = rrb.Spatial3DView(
        origin=ent.WORLD,
        name=VEHICLE_TITLE,
        eye_controls=rrb.EyeControls3D(
            position=[s * vehicle_extent for s in EYE_BEHIND], look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, -1.0]
        ),
    )
    flight = rrb.TextDocumentView(origin=ent.FLIGHT_INFO, name="Flight")
    panels = [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"), _time_panel(moment)]
    if not estimates:
        left = rrb.Vertical(vehicle, flight, row_shares=[3, 1])
        return rrb.Blueprint(rrb.Horizontal(left, _grid(raw), column_shares=[1, 1]), *panels)
    left = rrb.Vertical(
        vehicle,
        rrb.TextDocumentView(origin=ent.VERDICT, name="Verdict"),
        flight,
        rrb.TextLogView(origin=ent.EVENTS, name="Events"),
        row_shares=[3, 1.1, 1, 1],
    )
    whole = _whole_flight(moment)
    hidden = rrb.PlotLegend(visible=False)
    middle = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=ent.TYPE_PROBS, name="Type: none green, sym/asym red, longit. purple",
            axis_x=whole, axis_y=rrb.ScalarAxis(range=PROB_AXIS, zoom_lock=True), plot_legend=hidden,
        ),
        rrb.TimeSeriesView(
            origin=ent.ROTOR_PROBS, name=f"P(rotor damaged): {rotor_color_key(n_rotors)}",
            axis_x=whole, axis_y=rrb.ScalarAxis(range=PROB_AXIS, zoom_lock=True), plot_legend=hidden,
        ),
        rrb.TimeSeriesView(
            origin=ent.ESTIMATES_ROOT,
            contents=[ent.CUT_SUM, ent.CUT_DIFF, ent.CUT_TRAINED_MAX],
            name="Cut mm: sum orange, diff blue, grey trained max",
            axis_x=whole,
            axis_y=rrb.ScalarAxis(range=(0.0, 1.3 * cut_max_mm), zoom_lock=False) if cut_max_mm else None,
            plot_legend=hidden,
        ),
        rrb.Spatial2DView(
            origin="/spectrogram",
            name=_spectrogram_title(band_range, rotor_hz),
            visual_bounds=rrb.VisualBounds2D(x_range=spectrogram_bounds[0], y_range=spectrogram_bounds[1])
            if spectrogram_bounds else None,
        ),
        row_shares=[1, 1, 1, 1.4],
    )
    line = f", 1/rev {rotor_hz:.0f} white" if rotor_hz else ""
    bars = [
        rrb.BarChartView(
            origin=f"{ent.SPECTRA_ROOT}/{s}",
            contents=["$origin/**", ent.ROTOR_LINES],
            name=f"{_SPECTRUM_TITLES[s]} bands Hz{line}",
            plot_legend=hidden,
        )
        for s in spectra
    ]
    right_parts: list[rrb.Container | rrb.View] = [_grid(raw)]
    shares = [1.2]
    if bars:
        right_parts.append(_grid(bars))
        shares.append(1.2)
    if "torque" in spectra:
        # one tab strip that shows whole: the colour key in the first tab's name only
        names = {"mean": "Torque mean: r red p green y blue"}
        stats = [
            rrb.TimeSeriesView(
                origin=ent.TORQUE_MOMENTS, contents=[ent.TORQUE_MOMENTS], name=names.get(s, s), axis_x=whole,
                plot_legend=hidden, overrides={ent.TORQUE_MOMENTS: rr.SeriesLines.from_fields(visible_series=_shown(s))},
            )
            for s in ent.TORQUE_STATS
        ]
        if trim_history:
            stats.append(
                rrb.TimeSeriesView(origin=ent.TRIM_HISTORY, name="trim less healthy", axis_x=whole, plot_legend=hidden)
            )
        right_parts.append(rrb.Tabs(*stats, name="Torque statistics"))
        shares.append(0.8)
    right = rrb.Vertical(*right_parts, row_shares=shares)
    return rrb.Blueprint(rrb.Horizontal(left, middle, right, column_shares=[1.2, 1.0, 1.4]), *panels)


def _spectrogram_title(band_range: tuple[float, float] | None, rotor_hz: float | None) -> str:
    """``Spectrogram 1-106 Hz upward; ticks: 1/rev 83 Hz``: each channel's block holds the bands
    from its foot up, and white ticks beside the blocks mark the rotor frequency."""
    title = "Spectrogram" + (f" {band_range[0]:g}-{band_range[1]:g} Hz upward" if band_range else "")
    return title + (f"; ticks: 1/rev {rotor_hz:.0f} Hz" if rotor_hz else "")


def _raw_views(signals: Mapping[str, ent.SignalSlot]) -> list[rrb.View]:
    """One plot of the seconds before the cursor per signal; thrust and motor outputs (both
    normalised to [0, 1]) share one. Where a plot's entity holds other signals too, only its own
    series are visible."""
    raw_range = rrb.VisibleTimeRange(
        ent.TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-RAW_WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    widths: dict[str, int] = {}
    for slot in signals.values():
        widths[slot.entity] = max(widths.get(slot.entity, 0), slot.start + slot.width)
    views = []
    for s in signals:
        if s not in _SIGNAL_TITLES or (s == "thrust" and "motors" in signals):
            continue
        shown = [signals[x] for x in (("thrust", "motors") if s == "motors" else (s,)) if x in signals]
        visible: dict[str, list[bool]] = {}
        for slot in shown:
            mask = visible.setdefault(slot.entity, [False] * widths[slot.entity])
            mask[slot.start : slot.start + slot.width] = [True] * slot.width
        views.append(
            rrb.TimeSeriesView(
                origin=ent.SIGNALS_ROOT, contents=list(visible), name=_SIGNAL_TITLES[s], time_ranges=raw_range,
                plot_legend=rrb.PlotLegend(visible=False),
                overrides={e: rr.SeriesLines.from_fields(visible_series=m) for e, m in visible.items() if not all(m)},
            )
        )
    return views


def _shown(stat: str) -> list[bool]:
    """The visible series of TORQUE_MOMENTS in the tab of one statistic."""
    mask = [False] * (3 * len(ent.TORQUE_STATS))
    mask[ent.torque_stat_columns(stat)] = [True] * 3
    return mask


def _grid(views: Sequence[rrb.View]) -> rrb.Grid:
    """Views in a grid without an empty cell: two columns for an even count, one row otherwise."""
    n = len(views)
    return rrb.Grid(*views, grid_columns=2 if n % 2 == 0 else max(1, n))


def _whole_flight(moment: Moment | None) -> rrb.TimeAxis | None:
    if moment is None:
        return None
    return rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=moment.t_start),
            end=rrb.TimeRangeBoundary.absolute(seconds=moment.t_end),
        )
    )


def _time_panel(moment: Moment | None) -> rrb.TimePanel:
    if moment is None:
        return rrb.TimePanel(state="collapsed", timeline=ent.TIMELINE, play_state="following")
    return rrb.TimePanel(
        state="collapsed",
        timeline=ent.TIMELINE,
        play_state="playing",
        loop_mode="selection",
        playback_speed=moment.speed,
        time_selection=AbsoluteTimeRange(_nanos(moment.t), _nanos(moment.t + MOMENT_LOOP_S)),
    )


def _nanos(t: float) -> TimeInt:
    """``t`` seconds rounded to the nanosecond as rows logged at ``t`` are (``TimeInt(seconds=)``
    truncates, which can put the loop a nanosecond before the event it starts at)."""
    return TimeInt(nanos=round(t * 1e9))
