"""The propwatch command line: a thin typer app that parses, calls the library and prints."""

import logging
import os
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

import typer
from rich.console import Console

from propwatch import __version__
from propwatch.errors import PropwatchError
from propwatch.progress import Progress

app = typer.Typer(
    name="propwatch",
    help="Find damaged propellers in multirotor flight logs.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)
_state = {"debug": False}


def _version(value: bool) -> None:
    if value:
        console.print(f"propwatch {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks of internal errors.")] = False,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log progress details.")] = False,
) -> None:
    """Find damaged propellers in multirotor flight logs."""
    _state["debug"] = debug
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")


def _is_usage_error(exc: Exception) -> bool:
    """A bad command line (unknown option or command, missing argument, bad value): click's
    exceptions, or those of the copy of click that typer 0.2x vendors (``typer._click``), which
    do not derive from click's."""
    import click

    if isinstance(exc, click.exceptions.ClickException):
        return True
    return any(c.__name__ == "ClickException" and c.__module__.endswith("click.exceptions") for c in type(exc).__mro__)


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived: raised where the program is, so every temporary output is
    removed and every worker ended on the way out. Not a KeyboardInterrupt, which typer turns
    into a silent exit code."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _interrupt(signum: int, _frame: object) -> None:
    raise Interrupted(signum)


def _interrupted_by(exc: BaseException) -> int | None:
    """The signal behind an exception (click wraps a KeyboardInterrupt in its Abort), if any."""
    chain: list[BaseException] = []
    seen: BaseException | None = exc
    while seen is not None and seen not in chain:
        chain.append(seen)
        seen = seen.__cause__ or seen.__context__
    for e in chain:
        if isinstance(e, Interrupted):
            return e.signum
    if any(isinstance(e, KeyboardInterrupt) or any(c.__name__ == "Abort" for c in type(e).__mro__) for e in chain):
        return signal.SIGINT
    return None


def run() -> None:
    """Entry point: user errors print one line and exit 2; SIGINT and SIGTERM print one line and
    exit 130 and 143; internal errors exit 1."""
    previous = {signum: signal.signal(signum, _interrupt) for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        _run()
    finally:  # run in-process (tests, notebooks): leave the caller's handlers as they were
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _run() -> None:
    try:
        code = app(standalone_mode=False)
        if isinstance(code, int) and code:  # typer returns exit codes in non-standalone mode
            sys.exit(code)
    except PropwatchError as exc:
        err_console.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)
    except (typer.Exit, SystemExit) as exc:
        code = getattr(exc, "exit_code", getattr(exc, "code", 0))
        sys.exit(code)
    except BaseException as exc:  # noqa: BLE001 - the one place that turns bugs into exit code 1
        signum = _interrupted_by(exc)
        if signum is not None:
            for s in (signal.SIGINT, signal.SIGTERM):  # a second signal while exiting changes nothing
                signal.signal(s, signal.SIG_IGN)
            err_console.print(f"interrupted ({signal.Signals(signum).name})", markup=False)
            sys.exit(128 + signum)
        if not isinstance(exc, Exception):
            raise
        if _is_usage_error(exc):  # one line, like every other user error
            ctx = getattr(exc, "ctx", None)
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            message = exc.format_message()  # type: ignore[attr-defined]
            if message:  # empty: no command given, and the help is printed already
                err_console.print(f"error: {message}{hint}", markup=False, highlight=False, soft_wrap=True)
            sys.exit(exc.exit_code)  # type: ignore[attr-defined]
        if _state["debug"]:
            import traceback

            traceback.print_exc()
        else:
            err_console.print(
                f"internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)",
                markup=False,
                highlight=False,
                soft_wrap=True,
            )
        sys.exit(1)


# ---- commands -------------------------------------------------------------------------
# Each command lives in its own section below; keep them thin.


@contextmanager
def _bars(titles: dict[str, str] | None = None, transient: bool = True) -> Iterator[Progress]:
    """A rich progress display and a :data:`propwatch.progress.Progress` callback that shows one
    bar a step (named by ``titles`` where given)."""
    from rich.progress import BarColumn, TaskProgressColumn, TextColumn, TimeElapsedColumn
    from rich.progress import Progress as Bars

    columns = (TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(), TimeElapsedColumn())
    with Bars(*columns, console=err_console, transient=transient) as bars:
        tasks: dict[str, int] = {}

        def progress(step: str, fraction: float) -> None:
            if step not in tasks:
                tasks[step] = bars.add_task((titles or {}).get(step, step), total=1.0)
            bars.update(tasks[step], completed=min(max(fraction, 0.0), 1.0))

        yield progress


def _print(items: list) -> None:  # noqa: ANN001 - lines (str) and rich tables
    for item in items:
        if isinstance(item, str):
            console.print(item, markup=False, highlight=False, soft_wrap=True)
        else:
            console.print(item)


# ---- info ---------------------------------------------------------------------------------
@app.command()
def info(
    file: Annotated[str, typer.Argument(help="A propwatch flight file (.mcap), any log propwatch converts, or a model (.pwm).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Show a flight's duration, streams (samples, rate), vehicle, label, source and warnings (or a model's rate, bands and signals)."""
    import json
    import zipfile

    from propwatch.flightfile import load_any

    if file.lower().endswith(".pwm") or (zipfile.is_zipfile(file) if os.path.isfile(file) else False):
        from propwatch.models.modelfile import load_model, read_model_meta
        from propwatch.models.tables import model_description

        if as_json:
            print(json.dumps(read_model_meta(file), indent=2, default=str))
            return
        _print(model_description(load_model(file), file))
        return

    d = load_any(file).describe()
    if as_json:
        print(json.dumps(d, indent=2, default=str))
        return
    from rich.table import Table

    console.print(f"[bold]{file}[/bold]  {d['duration_s']:.2f} s, vehicle {d['vehicle']} ({d['rotors']} rotors)")
    console.print(f"label: {d['label'] or 'unlabelled'}   source: {d['source']['format'] or '?'} {d['source']['path']}")
    table = Table("stream", "samples", "rate (Hz)", "from (s)", "to (s)", "notes")
    for name, st in d["streams"].items():
        notes = [f"lacks {', '.join(st['absent'])}"] if st.get("absent") else []
        notes += [f"{st['gaps']} gap{'s' if st['gaps'] > 1 else ''} (no window spans one)"] if st.get("gaps") else []
        table.add_row(name, str(st["samples"]), f"{st['rate_hz']:.1f}", f"{st['t_start_s']:.3f}", f"{st['t_end_s']:.3f}",
                      "; ".join(notes))
    console.print(table)
    if d["ground_s"]:
        spans = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in d["ground_s"])
        console.print(f"on the ground, taking off or landing (no window): {spans}")
    for w in d["warnings"]:
        console.print(f"[yellow]warning:[/yellow] {w}")


# ---- replay -------------------------------------------------------------------------------
_DEFAULT_NOTE = "using the default model (trained on simulated F450 flights); pass --model to choose one"


def _load_model_or_default(model: str | None):  # noqa: ANN202 - returns a Cascade (lazy import)
    """The model file named, or the default model (trained with progress bars on first use)."""
    if model is not None:
        from propwatch.models.modelfile import load_model

        return load_model(model)
    from propwatch.models.default import default_model, default_model_path

    if default_model_path().is_file():
        return default_model()
    with _bars({"simulate": "simulating the default model's flights (once; cached)", "features": "features",
                "train": "training the default model (once; cached)"}) as progress:
        return default_model(progress)


@app.command()
def replay(
    flight: Annotated[str, typer.Argument(help="A flight file (.mcap) or any log propwatch converts.")],
    model: Annotated[str | None, typer.Option("--model", help="Model file; default: the built-in F450 model.")] = None,
    speed: Annotated[str, typer.Option("--speed", help="Replay speed factor (1 = the log's real rate) or 'max'.")] = "1",
    start: Annotated[float | None, typer.Option("--start", help="Start at this flight time (s).")] = None,
    end: Annotated[float | None, typer.Option("--end", help="Stop at this flight time (s).")] = None,
    rrd: Annotated[str | None, typer.Option("--rrd", help="Save a Rerun recording to this .rrd file.")] = None,
    live: Annotated[bool, typer.Option("--live", help="Stream to a Rerun viewer while replaying.")] = False,
    jsonl: Annotated[str | None, typer.Option("--jsonl", help="Write estimates, events and summary as JSON lines.")] = None,
    mcap_out: Annotated[str | None, typer.Option("--mcap-out", help="Write a copy of the flight with the estimates and events.")] = None,
) -> None:
    """Replay a flight through the detector at its real rate (or --speed) and print the verdict."""
    from propwatch.paths import check_input, check_outputs
    from propwatch.replay import ConsoleSink, JsonlSink, McapSink, Replayer
    from propwatch.replay.clock import parse_speed

    pace = parse_speed(speed)
    check_input(flight, directory_ok=True, what="flight")
    check_outputs([jsonl, rrd, mcap_out], [flight, model])
    cascade = _load_model_or_default(model)
    sinks: list = [ConsoleSink(console, live=console.is_terminal)]
    if jsonl:
        sinks.append(JsonlSink(jsonl))
    if mcap_out:
        sinks.append(McapSink(mcap_out, flight_file=flight))
    if rrd or live:
        from propwatch.viz import RerunSink

        sinks.append(RerunSink(path=rrd, live=live))
    replayer = Replayer(flight, cascade, speed=pace, sinks=sinks, start=start, end=end)  # refuses a flight that does not fit
    if model is None:
        console.print(_DEFAULT_NOTE)
    note = replayer.flight.vehicle.aliasing_note(cascade.feature_config.fs) or cascade.vehicle.aliasing_note(cascade.feature_config.fs)
    if note:
        console.print(f"note: {note}", markup=False, highlight=False, soft_wrap=True)
    replayer.run()


# ---- scan ---------------------------------------------------------------------------------
@app.command()
def scan(
    paths: Annotated[list[str], typer.Argument(help="Log files and folders (searched recursively).")],
    model: Annotated[str | None, typer.Option("--model", help="Model file; default: the built-in F450 model.")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, max=256, help="Parallel worker processes.")] = max(1, (os.cpu_count() or 1)),
    csv_out: Annotated[str | None, typer.Option("--csv", help="Write the report as CSV to this file.")] = None,
    cluster: Annotated[str | None, typer.Option("--cluster", help="Dask scheduler address (e.g. tcp://host:8786).")] = None,
) -> None:
    """Analyse many logs as fast as possible: one row per flight, failed files listed with the reason."""
    from propwatch.converters.discover import log_paths
    from propwatch.paths import check_outputs
    from propwatch.replay.scan import rows_table, write_csv
    from propwatch.replay.scan import scan as run_scan

    files = log_paths(paths)
    check_outputs([csv_out], [*files, model])
    if model is None:
        _load_model_or_default(None)  # caches the default model for the workers
        console.print(_DEFAULT_NOTE)
    t0 = time.perf_counter()
    with _bars({"scan": "scanning"}) as progress:
        rows = run_scan(files, model=model, jobs=jobs, cluster=cluster, progress=progress)
    seconds = time.perf_counter() - t0
    good = [r for r in rows if r.ok]
    if good:  # piped output is not cut to 80 columns: one report line per flight
        (console if console.is_terminal else Console(width=200)).print(rows_table(rows))
    for r in rows:
        if not r.ok:
            reason = r.error if r.path in (r.error or "") else f"{r.path}: {r.error}"
            console.print(f"failed: {reason}", markup=False, highlight=False, soft_wrap=True)
    console.print(f"{len(good)} analysed, {len(rows) - len(good)} failed in {seconds:.1f} s "
                  f"({len(rows) / max(seconds, 1e-9):.1f} files/s, {'cluster' if cluster else f'--jobs {jobs}'})")
    if csv_out:
        write_csv(rows, csv_out)
    if not good:
        raise PropwatchError(f"none of the {len(rows)} files could be analysed")


# ---- convert ------------------------------------------------------------------------------
@app.command()
def convert(
    inputs: Annotated[list[str], typer.Argument(help="Log files or folders (searched recursively).")],
    output: Annotated[str, typer.Option("--output", "-o", help="Output .mcap file (one input) or folder.")],
    fmt: Annotated[
        str, typer.Option("--format", help="auto|ulog|rosbag|tlog|dataflash|uavfd|csv|crazyflie|mcap (auto: from content).")
    ] = "auto",
    vehicle: Annotated[str | None, typer.Option("--vehicle", help="Vehicle preset or TOML file.")] = None,
    label: Annotated[str | None, typer.Option("--label", help="Damage label, e.g. none, asymmetric:0:15@1.")] = None,
    labels: Annotated[str | None, typer.Option("--labels", help="CSV table with columns path,label.")] = None,
    start: Annotated[str | None, typer.Option("--start", help="Cut from T seconds or P% of the flight.")] = None,
    end: Annotated[str | None, typer.Option("--end", help="Cut to T seconds or P% of the flight.")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, max=256, help="Parallel conversions.")] = 1,
    imu_topic: Annotated[str | None, typer.Option("--imu-topic", help="ROS bags: the sensor_msgs/Imu topic.")] = None,
    imu: Annotated[
        str | None, typer.Option(
            "--imu",
            help="The IMU to read: PX4 ULog fifo (high-rate logging) or combined; ArduPilot DataFlash imu, raw "
            "(GYR/ACC) or batch (ISBH/ISBD). Default: the highest-rate continuous one logged.",
        )
    ] = None,
    pwm_range: Annotated[str | None, typer.Option("--pwm-range", help="Motor PWM LOW:HIGH in µs (1000:2000).")] = None,
    motor_channels: Annotated[
        str | None, typer.Option("--motor-channels", help="Output channels of rotors 1..n, e.g. 1-4 or 9-14.")
    ] = None,
    columns: Annotated[
        str | None, typer.Option("--columns", help="Generic CSV: t=COL[:unit],acc_x=COL,... mapping.")
    ] = None,
    split_flights: Annotated[
        bool, typer.Option("--split-flights", help="One flight file per take-off-to-landing hop: NAME_hop1.mcap, ...")
    ] = False,
) -> None:
    """Convert flight logs (ULog, ROS bags, tlog, DataFlash, UAV-FD, CSV, Crazyflie) to propwatch MCAP files."""
    from pathlib import Path

    from propwatch.converters import FORMATS
    from propwatch.converters.batch import convert_file, convert_many, load_labels, plan, results_table
    from propwatch.converters.discover import is_ros2_bag
    from propwatch.errors import InvalidValueError
    from propwatch.paths import check_outputs

    if fmt not in FORMATS:
        raise InvalidValueError(f"unknown --format {fmt!r}: choose one of {', '.join(FORMATS)}")
    options = {"imu_topic": imu_topic, "imu": imu, "pwm_range": pwm_range, "motor_channels": motor_channels, "columns": columns}
    kwargs = {"format": fmt, "vehicle": vehicle, "label": label, "start": start, "end": end, "options": options,
              "split_flights": split_flights}
    job_list = plan(inputs, output, load_labels(labels) if labels else None, any_csv=columns is not None)
    if len(job_list) == 1 and not any(Path(i).is_dir() and not is_ros2_bag(Path(i)) for i in inputs):
        job = job_list[0]
        check_outputs([job.output], [job.source])
        written = convert_file(job.source, job.output, **{**kwargs, "label": label or job.label})
        for path, flight in written:
            console.print(f"{job.source} -> {path}  ({flight.duration:.1f} s, {', '.join(flight.streams())})", soft_wrap=True)
        for w in written[0][1].warnings:
            err_console.print(f"warning: {w}", markup=False, highlight=False, soft_wrap=True)
        return
    with _bars({"convert": "converting"}) as progress:
        results = convert_many(job_list, workers=jobs, progress=progress, **kwargs)
    console.print(results_table(results))
    failed = sum(not r.ok for r in results)
    console.print(f"{len(results) - failed} converted, {failed} failed (propwatch info FILE shows a flight's warnings)")
    if failed:
        raise PropwatchError(f"{failed} of {len(results)} inputs failed to convert (reasons in the table above)")


# ---- simulate -----------------------------------------------------------------------------
@app.command()
def simulate(
    output: Annotated[str, typer.Option("--output", "-o", help="Output folder for the .mcap flight files.")],
    vehicle: Annotated[
        str, typer.Option("--vehicle", help="f450, carbon-quad, hexa, crazyflie, or a vehicle TOML file with a params table.")
    ] = "f450",
    damage: Annotated[str, typer.Option("--damage", help="Damage label, e.g. none, asymmetric:0:15@1.")] = "none",
    duration: Annotated[float, typer.Option("--duration", help="Flight length in seconds.")] = 120.0,
    seed: Annotated[int, typer.Option("--seed", min=0, max=2**32 - 1, help="Random seed (same seed, same flight).")] = 0,
    wind: Annotated[bool, typer.Option("--wind", help="Outdoor flight with wind gusts.")] = False,
    campaign: Annotated[
        str | None, typer.Option("--campaign", help="Simulate a whole campaign instead ('paper': its 18 propellers).")
    ] = None,
    rotors: Annotated[str, typer.Option("--rotors", help="Campaign damage on rotor '1' or on 'all' rotors.")] = "1",
    extra_healthy: Annotated[
        int, typer.Option("--extra-healthy", min=0, max=999, help="Healthy flights of other seeds a campaign adds to its one (0: the paper's campaign).")
    ] = 12,
    airframe: Annotated[
        int, typer.Option("--airframe", min=0, max=2**31 - 1, help="Seed of the airframe's build trims (centre of mass, motor tilt and tolerances).")
    ] = 0,
    log_rate: Annotated[
        float | None,
        typer.Option(
            "--log-rate",
            help="IMU log rate in Hz (20 to 1998; default the vehicle's usual rate: 100 for crazyflie, 222 for the others).",
        ),
    ] = None,
    payload: Annotated[
        float, typer.Option("--payload", help="Payload in kg, carried at the centre of mass (default none).")
    ] = 0.0,
    com_offset: Annotated[
        str,
        typer.Option(
            "--com-offset",
            help="The loaded centre of mass off the rotors' centre: X,Y in metres, x forward, y right (default 0,0).",
        ),
    ] = "0,0",
) -> None:
    """Simulate flights with a damaged propeller and write them as propwatch MCAP files."""
    from pathlib import Path

    from propwatch.errors import InvalidValueError
    from propwatch.flightfile import write_flight
    from propwatch.labels import DamageLabel
    from propwatch.paths import check_output_folder
    from propwatch.sim import SIM_VEHICLES, flight_file_name, sim_vehicle
    from propwatch.sim import campaign as run_campaign
    from propwatch.sim import simulate as run_simulate
    from propwatch.sim.payload import loaded_params, parse_com_offset
    from propwatch.sim.simulator import resolve_log_rate
    from propwatch.vehicle import load_vehicle

    out = check_output_folder(output)
    custom = vehicle not in SIM_VEHICLES and vehicle.lower().endswith(".toml")
    veh = load_vehicle(vehicle) if custom else vehicle  # unknown names: the simulator says which exist
    name = Path(vehicle).stem if custom else vehicle
    if campaign is not None and damage != "none":
        raise InvalidValueError("give either --damage or --campaign, not both")
    label = DamageLabel.parse(damage)
    offset = parse_com_offset(com_offset)
    # check the vehicle, the rate and the load before the progress bar starts
    loaded_params(*sim_vehicle(veh), payload, offset, name)
    log_rate = resolve_log_rate(veh, log_rate)
    with _bars({"simulate": "simulating"}) as progress:
        if campaign is None:
            flights = [
                run_simulate(
                    veh, label, duration, seed, wind, progress=progress, airframe=airframe, log_rate=log_rate,
                    payload_kg=payload, com_offset_m=offset,
                )
            ]
        else:
            flights = run_campaign(
                campaign, rotors, veh, duration, seed, wind, progress=progress, airframe=airframe,
                extra_healthy=extra_healthy, log_rate=log_rate, payload_kg=payload, com_offset_m=offset,
            )
    for flight in flights:
        path = write_flight(flight, out / flight_file_name(flight, name, seed, airframe))
        console.print(f"{path}  ({flight.label}, {flight.duration:.1f} s)", markup=False, highlight=False, soft_wrap=True)


# ---- train / calibrate / evaluate ---------------------------------------------------------
def _logs(data: list[str], outputs: list[str | None], inputs: tuple[str | None, ...] = ()) -> list:  # noqa: ANN202
    """The log files under DATA (files, or folders searched recursively), after checking that no
    output is one of them or of ``inputs``."""
    from propwatch.converters.discover import log_paths
    from propwatch.paths import check_outputs

    files = log_paths(data)
    check_outputs(outputs, [*files, *inputs])
    return files


def _read(files: list) -> list:  # noqa: ANN001, ANN202 - list[Path] -> list[Flight] (lazy import)
    """Every flight of ``files`` (see ``_logs``), with a progress bar."""
    from propwatch.converters import read_logs

    with _bars({"read": "reading flights"}) as progress:
        return read_logs(files, progress)


def _labelled(files: list, flights: list) -> list:  # noqa: ANN001 - list[Path], list[Flight] (lazy import)
    """The flights (read from ``files``) with a damage label; each one without is named in a
    warning (a condition that is not a cut, such as CrazyPAD's tape on a propeller). All
    unlabelled: the trainer refuses them."""
    kept = [f for f in flights if f.label is not None]
    if kept:
        for path, f in zip(files, flights, strict=True):
            if f.label is None:
                what = f.metadata.get("condition") or "no damage label"
                err_console.print(f"warning: {path}: left out of training ({what})", markup=False, highlight=False, soft_wrap=True)
    return kept or flights


_TRAIN_STEPS = {"features": "features", "train": "training the stages"}


@app.command()
def train(
    data: Annotated[list[str], typer.Argument(help="Labelled flight files or folders (labels from the files' metadata).")],
    output: Annotated[str, typer.Option("--output", "-o", help="Model file to write (e.g. model.pwm).")],
    preset: Annotated[
        str,
        typer.Option(
            "--preset",
            help="Cascade design: default (the paper's features plus logs, trims and a trim history), "
            "portable (default without the trim history: for other airframes) or paper (exactly the paper's).",
        ),
    ] = "default",
    signals: Annotated[str, typer.Option("--signals", help="Comma-separated subset of acc,gyro,torque,thrust, or single IMU axes (gyro,acc_z,torque,thrust).")] = "acc,gyro,torque,thrust",
    extractor: Annotated[str, typer.Option("--extractor", help="Feature extractor: fast or reference.")] = "fast",
    augment: Annotated[str, typer.Option("--augment", help="Copy damage to other rotors: symmetry, rotation or none.")] = "symmetry",
    cross: Annotated[
        bool | None,
        typer.Option(
            "--cross/--no-cross",
            help="Give the rotor stage in-band acc/gyro correlations (not in the paper): they tell opposite and "
            "neighbouring rotors apart; train on flights of your own vehicle, as their signs depend on its frame. "
            "Default: on for a vehicle of more than four rotors (unless --preset paper), off for a quad.",
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, max=2**32 - 1, help="Random seed (same data and seed, same model).")] = 0,
    epochs: Annotated[int, typer.Option("--epochs", min=1, max=100_000, help="MLP training epochs (the paper: 200).")] = 200,
    rate: Annotated[
        str, typer.Option("--rate", help="The model's rate in Hz, or auto: the slowest training flight's, rounded down.")
    ] = "auto",
    bands: Annotated[
        str | None, typer.Option("--bands", help="Bands LOW:HIGH:WIDTH in Hz (default: 5 Hz from 1 Hz up to what the rate supports).")
    ] = None,
) -> None:
    """Train the detection cascade on labelled flights and write a model file."""
    from propwatch.errors import InvalidValueError
    from propwatch.models.cascade import Cascade
    from propwatch.models.dataset import check_vehicles
    from propwatch.models.features import FeatureConfig, parse_bands, slowest_rate, wants_cross
    from propwatch.models.modelfile import save_model
    from propwatch.models.tables import training_summary

    try:
        fs = None if rate.strip().lower() == "auto" else float(rate)
    except ValueError:
        raise InvalidValueError(f"--rate must be auto or a number of Hz, got {rate!r}") from None
    kw = {"extractor": extractor, "signals": tuple(s.strip() for s in signals.split(",") if s.strip()), "cross": bool(cross)}

    def config_at(hz: float) -> FeatureConfig:
        return FeatureConfig.at_rate(hz, bands=parse_bands(bands, hz) if bands else None, **kw)

    Cascade(config_at(fs or 222.0), preset, augment=augment, seed=seed, epochs=epochs)  # validates before reading data
    files = _logs(data, [output])
    flights = _labelled(files, _read(files))
    vehicle = check_vehicles(flights)
    auto_cross = (
        cross is None and preset != "paper" and wants_cross(vehicle.n_rotors, FeatureConfig(signals=kw["signals"]).channels)
        and any(f.label is not None and f.label.damaged for f in flights)  # a healthy-only model has no rotor stage
    )
    kw["cross"] = bool(cross) or auto_cross
    config = config_at(fs or slowest_rate(flights, FeatureConfig(signals=kw["signals"]).streams))
    cascade = Cascade(config, preset, augment=augment, seed=seed, epochs=epochs)
    with _bars(_TRAIN_STEPS) as progress:
        cascade.fit(flights, progress=progress)
    path = save_model(cascade, output)
    note = [f"the cross block is on for this {vehicle.n_rotors}-rotor vehicle (--no-cross leaves it out)"] if auto_cross else []
    _print([*training_summary(cascade), *note, f"model written to {path}"])


@app.command()
def calibrate(
    model: Annotated[str, typer.Argument(help="Model file from `propwatch train`.")],
    data: Annotated[list[str], typer.Argument(help="Flights of the vehicle to watch, with healthy propellers (files or folders).")],
    output: Annotated[str, typer.Option("--output", "-o", help="Calibrated model file to write.")],
) -> None:
    """Carry a model to the vehicle it will watch, from healthy flights of it.

    Measures the vehicle's rotor frequency (the 1/rev line, else its parameters), scales the
    model's bands by its ratio to the training vehicle's, maps the healthy signal levels and trims
    onto the training vehicle's, and prints what it measured and changed.
    """
    from propwatch.models.modelfile import load_model, save_model

    files = _logs(data, [output], (model,))
    cascade = load_model(model)
    before = cascade.healthy_trim_.copy()
    cascade.calibrate(_read(files))
    path = save_model(cascade, output)
    cal = cascade.summary_["calibration"]
    fmt = lambda v: ", ".join(f"{x:+.4f}" for x in v)  # noqa: E731
    n = cal["flights"]
    if "band_ratio" not in cal:  # a model of propwatch 0.8 or older: the trim history's zero only
        lines = [(
            f"healthy trim (torque roll, pitch, yaw) from {n} flight{'s' * (n != 1)}, "
            f"{cal['windows']} windows: {fmt(cascade.healthy_trim_)} (was {fmt(before)})"
        )]
    else:
        trained = cal["trained_rotor_hz"]
        lines = [
            f"measured on {n} healthy flight{'s' * (n != 1)} of {cal['vehicle']} ({cal['windows']} windows): rotor frequency "
            f"{cal['rotor_hz']['hz']:.1f} Hz ({cal['rotor_hz']['how']}); the training vehicle's "
            + (f"{trained['hz']:.1f} Hz ({trained['how']})" if trained.get("hz") else "is unknown, so the bands stay"),
            f"bands scaled by {cal['band_ratio']:.3f}: {cascade.feature_config.rate_summary}",
            f"signal levels: band energies moved by up to {cal['band_shift_max']:.2f} in log units"
            + (f"; torque commands scaled by {', '.join(f'{k:.2f}' for k in cal['torque_scale'])} and their healthy trim "
               f"{fmt(cascade.adapter_.torque_mean)} set to the training vehicle's {fmt(cascade.adapter_.trained_mean)}"
               if cal["torque_scale"] else ""),
        ]
        gate = cal.get("healthy_gate")
        if gate:
            lines.append(
                f"healthy against damaged: this vehicle's healthy windows ({gate['inputs']} inputs, threshold for "
                f"{100 * gate['false_alarm']:g}% false alarms on {gate['held_out_parts']} held-out parts); "
                "type, size and rotor: the carried model's"
            )
        worst = max(cal["damaged_windows"], default=0.0)
        if worst > 0.1:
            lines.append(
                f"warning: the calibrated model still calls {100 * worst:.0f}% of a calibration flight's windows damaged: "
                "it does not carry over well to this vehicle; a healthy-only model of it may serve better"
            )
    _print([*lines, f"model written to {path}"])


@app.command()
def evaluate(
    model: Annotated[str, typer.Argument(help="Model file from `propwatch train`.")],
    data: Annotated[list[str], typer.Argument(help="Labelled flight files or folders to evaluate on.")],
    json_out: Annotated[str | None, typer.Option("--json", help="Write the report as JSON to this file.")] = None,
    logo: Annotated[
        str | None, typer.Option("--logo", help="Leave-one-group-out: retrain without this damage (e.g. 20-20) and estimate it.")
    ] = None,
) -> None:
    """Evaluate a model on labelled flights: the paper's tables, optionally leave-one-group-out."""
    from propwatch.errors import InvalidValueError
    from propwatch.models.evaluate import evaluate as run_evaluate
    from propwatch.models.evaluate import leave_one_group_out, parse_group, write_report
    from propwatch.models.modelfile import load_model
    from propwatch.models.tables import evaluation_report

    files = _logs(data, [json_out], (model,))
    cascade = load_model(model)
    if logo is not None:
        parse_group(logo)
        if cascade.detection_only:
            raise InvalidValueError(
                f"{model} is a healthy-only model: it has no size estimate or rotor stage for --logo to retrain; "
                "train a cascade on damaged flights too"
            )
    flights = _read(files)
    with _bars({"predict": "predicting", **_TRAIN_STEPS}) as progress:
        rep = run_evaluate(cascade, flights, progress=progress)
        if logo is not None:
            rep["logo"] = leave_one_group_out(cascade, flights, logo, progress=progress)
    _print(evaluation_report(rep))
    if json_out:
        write_report(rep, json_out)
        console.print(f"report written to {json_out}", markup=False, highlight=False, soft_wrap=True)


# ---- view ---------------------------------------------------------------------------------
@app.command()
def view(
    file: Annotated[str, typer.Argument(help="A Rerun recording (.rrd) or any flight file propwatch reads.")],
    web: Annotated[bool, typer.Option("--web", help="Serve Rerun's web viewer instead of opening a window.")] = False,
    port: Annotated[int, typer.Option("--port", min=1, max=65535, help="HTTP port of the web viewer (with --web).")] = 9090,
    bind: Annotated[
        str,
        typer.Option("--bind", metavar="ADDRESS", help="Address the viewer listens on; 0.0.0.0 lets every host on the network in."),
    ] = "127.0.0.1",
) -> None:
    """Open a recording, or a flight's raw signals and 3D vehicle, in the Rerun viewer."""
    from propwatch.viz.viewer import view as open_view

    def say(line: str) -> None:
        err_console.print(line, markup=False, highlight=False, soft_wrap=True)

    raise typer.Exit(open_view(file, web=web, port=port, bind=bind, status=err_console.status, say=say))


# ---- demo ---------------------------------------------------------------------------------
@app.command()
def demo(
    out: Annotated[str, typer.Option("--out", "-o", help="Rerun recording to write.")] = "demo.rrd",
) -> None:
    """Run the detector on built-in simulated F450 flights (no data, no network) and write a recording.

    The first run trains the default model (a few minutes at most); later runs reuse it and the
    demo flights from the cache (delete it to start over).
    """
    from propwatch.demo import run_demo
    from propwatch.cache import cache_dir
    from propwatch.paths import check_outputs

    check_outputs([out])

    titles = {
        "simulate": "simulating the training campaign",
        "features": "features of the training flights",
        "train": "training the default model",
        "flights": "demo flights",
        "replay damaged": "replaying the damaged flight",
        "replay healthy": "replaying the healthy flight",
        "write": f"writing {out}",
    }
    with _bars(titles, transient=False) as progress:
        results = run_demo(out, progress)
    for r in results:
        console.print(f"[bold]{r.name}[/bold] flight (truth: {r.label}): {r.summary.sentence()}", highlight=False)
    _print([
        f"recording written to {out}; open it with:  propwatch view {out}   (or: rerun {out})",
        f"cache: {cache_dir()} (delete it to retrain and resimulate)",
    ])
