"""The default blueprint: everything a flight-test engineer looks at, laid out on open.

Left: the 3D vehicle (rotors coloured by damage probability) over the event log. Middle: the
per-window estimates (damage type, rotor, cut size) over the spectrogram. Right: the raw
signals, the band spectrum of the current window and the torque statistics.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from propwatch.viz import entities as ent

_SIGNAL_TITLES = {
    "acc": "Accelerometer (m/s²)",
    "gyro": "Gyroscope (rad/s)",
    "torque": "Torque commands",
    "thrust": "Thrust command",
    "motors": "Motor outputs",
}
#: Raw signals show the last seconds before the time cursor, where the vibration is visible.
RAW_WINDOW_S = 2.0


def default_blueprint(
    streams: Sequence[str], spectra: Sequence[str] = (), estimates: bool = True, trim_history: bool = False
) -> rrb.Blueprint:
    """The layout for a recording of ``streams`` (raw signals present), band spectra of the
    ``spectra`` signals, the detector's views when ``estimates`` is true, and beside the torque
    statistics the trim history when ``trim_history`` is true."""
    raw_range = rrb.VisibleTimeRange(
        ent.TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-RAW_WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    raw = [
        rrb.TimeSeriesView(origin=ent.signal_entity(s), name=_SIGNAL_TITLES[s], time_ranges=raw_range)
        for s in streams
        if s in _SIGNAL_TITLES
    ]
    vehicle = rrb.Spatial3DView(
        origin=ent.WORLD,
        name="Vehicle: rotor colour = damage probability",
        # behind, left of and above the vehicle (NED: up is -z)
        eye_controls=rrb.EyeControls3D(position=[-0.55, -0.45, -0.45], look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, -1.0]),
    )
    if not estimates:
        return rrb.Blueprint(
            rrb.Horizontal(vehicle, rrb.Vertical(*raw), column_shares=[1, 1]),
            rrb.BlueprintPanel(state="collapsed"),
            rrb.SelectionPanel(state="collapsed"),
        )
    left = rrb.Vertical(vehicle, rrb.TextLogView(origin=ent.EVENTS, name="Events"), row_shares=[3, 1])
    middle = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=ent.TYPE_PROBS, name="Damage type probability", axis_y=rrb.ScalarAxis(range=(0.0, 1.0))
        ),
        rrb.TimeSeriesView(
            origin=ent.ROTOR_PROBS, name="Rotor damage probability", axis_y=rrb.ScalarAxis(range=(0.0, 1.0))
        ),
        rrb.TimeSeriesView(
            origin=ent.ESTIMATES_ROOT,
            contents=[ent.CUT_SUM, ent.CUT_DIFF],
            name="Cut estimate (mm), running ±1σ",
        ),
        rrb.Spatial2DView(origin="/spectrogram", name="Spectrogram: band energy over the flight"),
        row_shares=[1, 1, 1, 1.4],
    )
    bars = [
        rrb.BarChartView(origin=f"{ent.SPECTRA_ROOT}/{s}", name=f"{s} band spectrum (Hz)") for s in spectra
    ]
    stats = [
        rrb.TimeSeriesView(origin=ent.torque_stat_entity(s), name=s) for s in ent.TORQUE_STATS
    ]
    if trim_history:
        stats.append(rrb.TimeSeriesView(origin=ent.TRIM_HISTORY, name="trim history less healthy trim"))
    right_parts: list[rrb.Container | rrb.View] = [rrb.Grid(*raw, grid_columns=2)]
    shares = [1.2]
    if bars:
        right_parts.append(rrb.Grid(*bars, grid_columns=2))
        shares.append(1.2)
    if "torque" in spectra:
        right_parts.append(rrb.Grid(*stats, grid_columns=len(stats)))
        shares.append(0.6)
    right = rrb.Vertical(*right_parts, row_shares=shares)
    return rrb.Blueprint(
        rrb.Horizontal(left, middle, right, column_shares=[1.2, 1.0, 1.4]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )
