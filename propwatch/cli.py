"""The propwatch command line: a thin typer app that parses, calls the library and prints."""

from __future__ import annotations

import logging
import os
import sys
from typing import Annotated

import typer
from rich.console import Console

from propwatch import __version__
from propwatch.errors import PropwatchError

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


def run() -> None:
    """Entry point: user errors print one line and exit 2; internal errors exit 1."""
    try:
        app(standalone_mode=False)
    except PropwatchError as exc:
        err_console.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)
    except (typer.Exit, SystemExit) as exc:
        code = getattr(exc, "exit_code", getattr(exc, "code", 0))
        sys.exit(code)
    except typer.Abort:
        err_console.print("aborted", markup=False)
        sys.exit(130)
    except Exception as exc:  # noqa: BLE001 - the one place that turns bugs into exit code 1
        if _is_usage_error(exc):  # one line, like every other user error
            ctx = getattr(exc, "ctx", None)
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            err_console.print(f"error: {exc.format_message()}{hint}", markup=False, highlight=False, soft_wrap=True)  # type: ignore[attr-defined]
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


# ---- info ---------------------------------------------------------------------------------
@app.command()
def info(
    file: Annotated[str, typer.Argument(help="A propwatch flight file (.mcap) or any log propwatch converts.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Show a flight's duration, streams (samples, rate), vehicle, label, source and warnings."""
    import json

    from propwatch.flightfile import load_any

    d = load_any(file).describe()
    if as_json:
        print(json.dumps(d, indent=2, default=str))
        return
    from rich.table import Table

    console.print(f"[bold]{file}[/bold]  {d['duration_s']:.2f} s, vehicle {d['vehicle']} ({d['rotors']} rotors)")
    console.print(f"label: {d['label'] or 'unlabelled'}   source: {d['source']['format'] or '?'} {d['source']['path']}")
    table = Table("stream", "samples", "rate (Hz)", "from (s)", "to (s)")
    for name, s in d["streams"].items():
        table.add_row(name, str(s["samples"]), f"{s['rate_hz']:.1f}", f"{s['t_start_s']:.3f}", f"{s['t_end_s']:.3f}")
    console.print(table)
    for w in d["warnings"]:
        console.print(f"[yellow]warning:[/yellow] {w}")


# ---- replay -------------------------------------------------------------------------------
def _load_model_or_default(model: str | None):  # noqa: ANN202 - returns a Cascade (lazy import)
    """The model file named, or the default model (said on stderr)."""
    if model is not None:
        from propwatch.models.modelfile import load_model

        return load_model(model)
    from propwatch.models.default import default_model, default_model_path

    console.print("using the default model (trained on simulated F450 flights); pass --model to choose one")
    if default_model_path().is_file():
        return default_model()
    from rich.progress import Progress

    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("training the default model (once; cached)", total=2.0)
        return default_model(lambda stage, f: bar.update(task, completed=f + (stage == "train")))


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
    from pathlib import Path

    from propwatch.replay import ConsoleSink, JsonlSink, McapSink, Replayer
    from propwatch.replay.clock import parse_speed

    pace = parse_speed(speed)
    if not Path(flight).exists():
        from propwatch.errors import InputNotFoundError

        raise InputNotFoundError(f"no such file: {flight}")
    cascade = _load_model_or_default(model)
    sinks: list = [ConsoleSink(console, live=console.is_terminal)]
    if jsonl:
        sinks.append(JsonlSink(jsonl))
    if mcap_out:
        sinks.append(McapSink(mcap_out, flight_file=flight))
    if rrd or live:
        from propwatch.viz import RerunSink

        sinks.append(RerunSink(path=rrd, live=live))
    try:
        Replayer(flight, cascade, speed=pace, sinks=sinks, start=start, end=end).run()
    except KeyboardInterrupt:  # Ctrl-C during a live replay: outputs already discarded
        raise typer.Abort() from None


# ---- scan ---------------------------------------------------------------------------------
@app.command()
def scan(
    paths: Annotated[list[str], typer.Argument(help="Log files and folders (searched recursively).")],
    model: Annotated[str | None, typer.Option("--model", help="Model file; default: the built-in F450 model.")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Parallel worker processes.")] = max(1, (os.cpu_count() or 1)),
    csv_out: Annotated[str | None, typer.Option("--csv", help="Write the report as CSV to this file.")] = None,
    cluster: Annotated[str | None, typer.Option("--cluster", help="Dask scheduler address (e.g. tcp://host:8786).")] = None,
) -> None:
    """Analyse many logs as fast as possible: one row per flight, failed files listed with the reason."""
    from rich.progress import Progress
    from rich.table import Table

    from propwatch.errors import PropwatchError
    from propwatch.replay.scan import expand_paths, scan as run_scan, write_csv

    files = expand_paths(paths)
    if model is None:
        _load_model_or_default(None)  # says so, and caches the default model for the workers
    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("scanning", total=len(files))
        rows = run_scan(files, model=model, jobs=jobs, cluster=cluster, progress=lambda _: bar.advance(task))
    good = [r for r in rows if r.ok]
    bad = [r for r in rows if not r.ok]
    table = Table(box=None, title=f"{len(good)} flights")
    table.add_column("file", overflow="fold", min_width=24)
    for name in ("verdict", "rotor", "family", "sum mm", "diff mm", "conf", "damaged", "warnings"):
        table.add_column(name, no_wrap=True, justify="left" if name in ("verdict", "family") else "right")
    num = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    for r in good:
        table.add_row(
            r.path, r.verdict, "-" if r.rotor is None else str(r.rotor), r.family or "-",
            f"{num(r.cut_sum_mm)}±{num(r.cut_sum_std)}", f"{num(r.cut_diff_mm)}±{num(r.cut_diff_std)}",
            f"{r.confidence:.2f}", f"{100 * r.damaged_fraction:.0f}%", str(r.warnings.count("; ") + 1 if r.warnings else 0),
        )
    if good:  # piped output is not cut to 80 columns: one report line per flight
        (console if console.is_terminal else Console(width=200)).print(table)
    for r in bad:
        reason = r.error if r.path in (r.error or "") else f"{r.path}: {r.error}"
        console.print(f"failed: {reason}", markup=False, highlight=False, soft_wrap=True)
    console.print(f"{len(good)} analysed, {len(bad)} failed")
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
        str, typer.Option("--format", help="auto|ulog|rosbag|tlog|dataflash|uavfd|csv|mcap (auto: from content).")
    ] = "auto",
    vehicle: Annotated[str | None, typer.Option("--vehicle", help="Vehicle preset or TOML file.")] = None,
    label: Annotated[str | None, typer.Option("--label", help="Damage label, e.g. none, asymmetric:0:15@1.")] = None,
    labels: Annotated[str | None, typer.Option("--labels", help="CSV table with columns path,label.")] = None,
    start: Annotated[str | None, typer.Option("--start", help="Cut from T seconds or P% of the flight.")] = None,
    end: Annotated[str | None, typer.Option("--end", help="Cut to T seconds or P% of the flight.")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Parallel conversions.")] = 1,
    imu_topic: Annotated[str | None, typer.Option("--imu-topic", help="ROS bags: the sensor_msgs/Imu topic.")] = None,
    pwm_range: Annotated[str | None, typer.Option("--pwm-range", help="Motor PWM LOW:HIGH in µs (1000:2000).")] = None,
    motor_channels: Annotated[
        str | None, typer.Option("--motor-channels", help="Output channels of rotors 1..n, e.g. 1-4 or 9-14.")
    ] = None,
    columns: Annotated[
        str | None, typer.Option("--columns", help="Generic CSV: t=COL[:unit],acc_x=COL,... mapping.")
    ] = None,
) -> None:
    """Convert flight logs (ULog, ROS bags, tlog, DataFlash, UAV-FD, CSV) to propwatch MCAP files."""
    from pathlib import Path

    from rich.progress import Progress
    from rich.table import Table

    from propwatch.converters import FORMATS
    from propwatch.converters.batch import convert_file, convert_many, load_labels, plan
    from propwatch.errors import InvalidValueError

    if fmt not in FORMATS:
        raise InvalidValueError(f"unknown --format {fmt!r}: choose one of {', '.join(FORMATS)}")
    options = {"imu_topic": imu_topic, "pwm_range": pwm_range, "motor_channels": motor_channels, "columns": columns}
    kwargs = {"format": fmt, "vehicle": vehicle, "label": label, "start": start, "end": end, "options": options}
    job_list = plan(inputs, output, load_labels(labels) if labels else None, any_csv=columns is not None)
    if len(job_list) == 1 and not any(Path(i).is_dir() and not (Path(i) / "metadata.yaml").exists() for i in inputs):
        job = job_list[0]
        flight = convert_file(job.source, job.output, **{**kwargs, "label": label or job.label})
        console.print(
            f"{job.source} -> {job.output}  ({flight.duration:.1f} s, {', '.join(flight.streams())})", soft_wrap=True
        )
        for w in flight.warnings:
            err_console.print(f"warning: {w}", markup=False, highlight=False, soft_wrap=True)
        return
    with Progress(console=err_console, transient=True) as progress:
        task = progress.add_task("converting", total=len(job_list))
        results = convert_many(job_list, workers=jobs, on_result=lambda r: progress.advance(task), **kwargs)
    table = Table()
    for name in ("input", "output", "duration (s)", "warnings / reason"):
        table.add_column(name, overflow="fold")
    for r in results:
        if r.ok:
            table.add_row(r.job.name, _shown(r.job.output), f"{r.duration_s:.1f}", str(len(r.warnings)))
        else:
            table.add_row(r.job.name, "[red]failed[/red]", "", r.error or "")
    console.print(table)
    failed = sum(not r.ok for r in results)
    console.print(f"{len(results) - failed} converted, {failed} failed (propwatch info FILE shows a flight's warnings)")
    if failed:
        raise PropwatchError(f"{failed} of {len(results)} inputs failed to convert (reasons in the table above)")


def _shown(path: object) -> str:
    """A path relative to the working directory when it lies below it."""
    text = str(path)
    rel = os.path.relpath(text)
    return text if rel.startswith("..") else rel


# ---- simulate -----------------------------------------------------------------------------
@app.command()
def simulate(
    output: Annotated[str, typer.Option("--output", "-o", help="Output folder for the .mcap flight files.")],
    vehicle: Annotated[str, typer.Option("--vehicle", help="f450, carbon-quad, hexa, or a vehicle TOML file with a params table.")] = "f450",
    damage: Annotated[str, typer.Option("--damage", help="Damage label, e.g. none, asymmetric:0:15@1.")] = "none",
    duration: Annotated[float, typer.Option("--duration", help="Flight length in seconds.")] = 120.0,
    seed: Annotated[int, typer.Option("--seed", help="Random seed (same seed, same flight).")] = 0,
    wind: Annotated[bool, typer.Option("--wind", help="Outdoor flight with wind gusts.")] = False,
    campaign: Annotated[
        str | None, typer.Option("--campaign", help="Simulate a whole campaign instead ('paper': its 18 propellers).")
    ] = None,
    rotors: Annotated[str, typer.Option("--rotors", help="Campaign damage on rotor '1' or on 'all' rotors.")] = "1",
    airframe: Annotated[
        int, typer.Option("--airframe", help="Seed of the airframe's build trims (centre of mass, motor tilt and tolerances).")
    ] = 0,
) -> None:
    """Simulate flights with a damaged propeller and write them as propwatch MCAP files."""
    from pathlib import Path

    from rich.progress import Progress

    from propwatch.errors import InvalidValueError
    from propwatch.flightfile import write_flight
    from propwatch.labels import DamageLabel
    from propwatch.sim import SIM_VEHICLES, sim_vehicle
    from propwatch.sim import campaign as run_campaign
    from propwatch.sim import simulate as run_simulate
    from propwatch.vehicle import load_vehicle

    out = Path(output)
    if out.exists() and not out.is_dir():
        raise InvalidValueError(f"output {out} exists and is not a folder")
    custom = vehicle not in SIM_VEHICLES and vehicle.lower().endswith(".toml")
    veh = load_vehicle(vehicle) if custom else vehicle  # unknown names: the simulator says which exist
    name = Path(vehicle).stem if custom else vehicle
    if campaign is not None and damage != "none":
        raise InvalidValueError("give either --damage or --campaign, not both")
    label = DamageLabel.parse(damage)
    sim_vehicle(veh)  # check the vehicle before the progress bar starts
    frame = f"_a{airframe}" if airframe else ""  # file names of the default airframe carry no suffix
    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("simulating", total=1.0)
        tick = lambda f: bar.update(task, completed=f)  # noqa: E731
        if campaign is None:
            flights = [run_simulate(veh, label, duration, seed, wind, progress=tick, airframe=airframe)]
            names = [f"{name}_{_label_slug(label)}_s{seed}{frame}.mcap"]
        else:
            flights = run_campaign(campaign, rotors, veh, duration, seed, wind, progress=tick, airframe=airframe)
            names = [
                f"{name}_{campaign}_p{f.metadata['propeller']:02d}_{_label_slug(f.label)}_s{seed}{frame}.mcap" for f in flights
            ]
    for flight, file_name in zip(flights, names):
        path = write_flight(flight, out / file_name)
        console.print(f"{path}  ({flight.label}, {flight.duration:.1f} s)", markup=False, highlight=False, soft_wrap=True)


def _label_slug(label: object) -> str:
    """A file-name-safe form of a damage label: asymmetric:0:15@1 -> asymmetric_0_15_r1."""
    return str(label).replace("@", "_r").replace(":", "_").replace(".", "p")


# ---- train / evaluate ---------------------------------------------------------------------
def _read_flights(data: list[str], what: str) -> list:  # noqa: ANN202 - list[Flight] (lazy import)
    """Every flight under DATA (files, or folders searched recursively), with a progress bar."""
    from dataclasses import replace
    from pathlib import Path

    from rich.progress import Progress

    from propwatch.converters import read_log
    from propwatch.converters.batch import find_logs
    from propwatch.errors import InputNotFoundError

    files: list[Path] = []
    for item in data:
        p = Path(item)
        if not p.exists():
            raise InputNotFoundError(f"{what} data not found: {p}")
        found = find_logs(p) if p.is_dir() and not (p / "metadata.yaml").is_file() else [p]
        if not found:
            raise InputNotFoundError(f"no flight files found under {p}")
        files.extend(found)
    flights = []
    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task(f"reading {len(files)} flights", total=len(files))
        for f in files:
            flight = read_log(f)
            if not flight.source.path:  # simulated flights: name them by the file they came from
                flight = replace(flight, source=replace(flight.source, path=str(f)))
            flights.append(flight)
            bar.advance(task)
    return flights


def _stage_bar(bar, description: str):  # noqa: ANN001, ANN202 - rich Progress -> progress callback
    task = bar.add_task(description, total=1.0)
    return lambda done, total, _name: bar.update(task, completed=done / max(total, 1))


@app.command()
def train(
    data: Annotated[list[str], typer.Argument(help="Labelled flight files or folders (labels from the files' metadata).")],
    output: Annotated[str, typer.Option("--output", "-o", help="Model file to write (e.g. model.pwm).")],
    signals: Annotated[str, typer.Option("--signals", help="Comma-separated subset of acc,gyro,torque,thrust.")] = "acc,gyro,torque,thrust",
    extractor: Annotated[str, typer.Option("--extractor", help="Feature extractor: fast or reference.")] = "fast",
    augment: Annotated[str, typer.Option("--augment", help="Copy damage to other rotors: symmetry, rotation or none.")] = "symmetry",
    seed: Annotated[int, typer.Option("--seed", help="Random seed (same data and seed, same model).")] = 0,
    epochs: Annotated[int, typer.Option("--epochs", help="MLP training epochs (the paper: 200).")] = 200,
    cross: Annotated[
        bool,
        typer.Option(
            "--cross/--no-cross",
            help="Add in-band acc/gyro correlations (not in the paper): they tell opposite rotors apart; "
            "train on flights of your own vehicle, as their signs depend on its frame.",
        ),
    ] = False,
    paper_inputs: Annotated[
        bool,
        typer.Option(
            "--paper-inputs",
            help="Train every stage on the paper's features only: without the size of the roll and pitch trims "
            "(type and size stages), without log band energies (all stages), the logs of the torque moments "
            "and trims (type stage) and the trim history (every stage).",
        ),
    ] = False,
    trim_windows: Annotated[
        int,
        typer.Option(
            "--trim-windows",
            help="Windows the trim history averages the torque commands over (not in the paper; 0: off). "
            "Its healthy trim comes from the healthy training flights.",
        ),
    ] = 50,
    mlp_members: Annotated[
        int, typer.Option("--mlp-members", help="MLPs averaged per size estimate, each trained on another seed (the paper: 1).")
    ] = 3,
) -> None:
    """Train the detection cascade on labelled flights and write a model file."""
    from rich.progress import Progress
    from rich.table import Table

    from propwatch.models.cascade import Cascade
    from propwatch.models.features import FeatureConfig
    from propwatch.models.modelfile import save_model

    config = FeatureConfig(extractor, signals=tuple(s.strip() for s in signals.split(",") if s.strip()), cross=cross)
    # validates before reading data
    cascade = Cascade(
        config, augment=augment, seed=seed, epochs=epochs, abs_trim=not paper_inputs, log_energies=not paper_inputs,
        log_classifiers=not paper_inputs, mlp_members=mlp_members, trim_windows=0 if paper_inputs else trim_windows,
    )
    flights = _read_flights(data, "training")
    with Progress(console=err_console, transient=True) as bar:
        cascade.fit(flights, progress=_stage_bar(bar, "features"))
    path = save_model(cascade, output)
    s = cascade.summary_
    extras = [
        name
        for name, on in (
            ("cross correlations", config.cross),
            ("|roll/pitch trim|", cascade.abs_trim and config.has_torque),
            (f"a {cascade.trim_windows}-window trim history", cascade.uses_trim_history),
            ("logs", cascade.log_classifiers or cascade.log_energies),
        )
        if on
    ]
    features = f"{config.extractor} features{' with ' + ' and '.join(extras) if extras else ''}"
    console.print(f"trained on {s['flights']} flights, {s['windows']} windows ({features}, {','.join(config.signals)}, augment {augment})")
    table = Table("stage", "samples", "detail")
    table.add_row("damage type", str(s["type_samples"]), ", ".join(s["families"]))
    for fam, r in s["rotor"].items():
        table.add_row(f"rotor ({fam})", str(r["samples"]), "rotors " + ",".join(map(str, r["rotors"])))
    for fam, e in s["estimators"].items():
        table.add_row(
            f"size ({fam})",
            str(e["n_train"]),
            f"{e['members']} MLPs, val MSE {', '.join(f'{v:.2f}' for v in e['val_mse_members_mm2'])} mm²",
        )
    console.print(table)
    if s["missing_families"]:
        console.print(f"no training data for: {', '.join(s['missing_families'])} (the model never predicts them)")
    if cascade.uses_trim_history:
        console.print(
            "the trim history is measured from these flights' healthy trim: before watching another airframe, "
            "run `propwatch calibrate` on a healthy flight of it", markup=False, highlight=False,
        )
    console.print(f"model written to {path}", markup=False, highlight=False, soft_wrap=True)


@app.command()
def calibrate(
    model: Annotated[str, typer.Argument(help="Model file from `propwatch train`.")],
    data: Annotated[list[str], typer.Argument(help="Flights of the vehicle to watch, with healthy propellers (files or folders).")],
    output: Annotated[str, typer.Option("--output", "-o", help="Calibrated model file to write.")],
) -> None:
    """Zero a model's trim history on healthy flights of the vehicle it will watch."""
    from propwatch.models.modelfile import load_model, save_model

    cascade = load_model(model)
    before = cascade.healthy_trim_.copy()
    cascade.calibrate(_read_flights(data, "calibration"))
    path = save_model(cascade, output)
    cal = cascade.summary_["calibration"]
    fmt = lambda v: ", ".join(f"{x:+.4f}" for x in v)  # noqa: E731
    console.print(
        f"healthy trim (torque roll, pitch, yaw) from {cal['flights']} flight{'s' * (cal['flights'] != 1)}, "
        f"{cal['windows']} windows: "
        f"{fmt(cascade.healthy_trim_)} (was {fmt(before)})"
    )
    console.print(f"model written to {path}", markup=False, highlight=False, soft_wrap=True)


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
    from rich.progress import Progress
    from rich.table import Table

    from propwatch.models.evaluate import evaluate as run_evaluate, leave_one_group_out, parse_group, write_report
    from propwatch.models.modelfile import load_model

    cascade = load_model(model)
    if logo is not None:
        parse_group(logo)
    flights = _read_flights(data, "evaluation")
    with Progress(console=err_console, transient=True) as bar:
        rep = run_evaluate(cascade, flights, progress=_stage_bar(bar, "predicting"))
        if logo is not None:
            rep["logo"] = leave_one_group_out(cascade, flights, logo, progress=_stage_bar(bar, f"retraining without {logo}"))
    pct = lambda v: "-" if v is None else f"{100 * v:.1f}"  # noqa: E731
    num = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
    t = rep["type"]
    table = Table("flight", "label", *[f"{f} %" for f in t["labels"]], title="damage type per flight")
    for r in t["per_flight"]:
        table.add_row(r["flight"], r["label"], *[pct(r["fractions"][f]) for f in t["labels"]])
    console.print(table)
    console.print(f"damage-type accuracy: {pct(t['accuracy'])} % of {rep['windows']} windows")
    r = rep["rotor"]
    if r["confusion"] is not None:
        table = Table("true \\ predicted", *r["labels"], title="rotor localisation (% of each true rotor's windows)")
        for name, row in zip(r["labels"], r["confusion"]):
            total = max(sum(row), 1)
            table.add_row(name, *[f"{100 * c / total:.1f}" for c in row])
        console.print(table)
        right = sum(f["true"] == f["predicted"] for f in r["per_flight"])
        console.print(
            f"rotor accuracy: {pct(r['accuracy'])} % of windows; by flight (largest mean rotor probability "
            f"over its windows): {right} of {len(r['per_flight'])} flights"
        )
    e = rep["estimate"]
    if e["per_flight"]:
        table = Table("flight", "label", "sum", "error", "std", "diff", "error", "std", title="cut estimates (mm)")
        for p in e["per_flight"]:
            table.add_row(
                p["flight"], p["label"], num(p["mean_sum"]), num(p["error_sum"]), num(p["std_sum"]),
                num(p["mean_diff"]), num(p["error_diff"]), num(p["std_diff"]),
            )
        console.print(table)
        console.print(
            f"MAE sum {num(e['mae_sum_mm'])} mm, diff {num(e['mae_diff_mm'])} mm; "
            f"MSE sum {num(e['mse_sum_mm2'])} mm², diff {num(e['mse_diff_mm2'])} mm²"
        )
    if "logo" in rep:
        g = rep["logo"]
        console.print(
            f"leave-one-out {g['group']}: sum {num(g['mean_sum'])} mm, diff {num(g['mean_diff'])} mm -> "
            f"tips {num(g['d1'])} / {num(g['d2'])} mm (errors {num(g['error_d1'])} / {num(g['error_d2'])} mm)"
        )
    if json_out:
        write_report(rep, json_out)
        console.print(f"report written to {json_out}", markup=False, highlight=False, soft_wrap=True)


# ---- view ---------------------------------------------------------------------------------
@app.command()
def view(
    file: Annotated[str, typer.Argument(help="A Rerun recording (.rrd) or any flight file propwatch reads.")],
    web: Annotated[bool, typer.Option("--web", help="Serve Rerun's web viewer instead of opening a window.")] = False,
    port: Annotated[int, typer.Option("--port", help="HTTP port of the web viewer (with --web).")] = 9090,
) -> None:
    """Open a recording, or a flight's raw signals and 3D vehicle, in the Rerun viewer."""
    from propwatch.viz.viewer import view as open_view

    if web:
        err_console.print(f"serving the web viewer on http://localhost:{port} (Ctrl-C to stop)")
    raise typer.Exit(open_view(file, web=web, port=port, status=err_console.status))


# ---- demo ---------------------------------------------------------------------------------
@app.command()
def demo(
    out: Annotated[str, typer.Option("--out", "-o", help="Rerun recording to write.")] = "demo.rrd",
) -> None:
    """Run the detector on built-in simulated F450 flights (no data, no network) and write a recording.

    The first run trains the default model (a few minutes at most); later runs reuse it and the
    demo flights from the cache ($PROPWATCH_CACHE or ~/.cache/propwatch; delete it to start over).
    """
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    from propwatch.demo import run_demo
    from propwatch.models.default import cache_dir

    titles = {
        "simulate": "simulating the training campaign",
        "train": "training the default model",
        "flights": "demo flights",
        "replay damaged": "replaying the damaged flight",
        "replay healthy": "replaying the healthy flight",
        "write": f"writing {out}",
    }
    columns = (TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(), TimeElapsedColumn())
    with Progress(*columns, console=err_console, transient=False) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, fraction: float) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(titles.get(stage, stage), total=1.0)
            bar.update(tasks[stage], completed=min(max(fraction, 0.0), 1.0))

        results = run_demo(out, progress)
    for r in results:
        console.print(f"[bold]{r.name}[/bold] flight (truth: {r.label}): {r.summary.sentence()}", highlight=False)
    console.print(f"recording written to {out}; open it with:  propwatch view {out}   (or: rerun {out})", markup=False, highlight=False, soft_wrap=True)
    console.print(f"cache: {cache_dir()} (delete it to retrain and resimulate)", markup=False, highlight=False, soft_wrap=True)
