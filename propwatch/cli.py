"""The propwatch command line: a thin typer app that parses, calls the library and prints."""

from __future__ import annotations

import logging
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
        import click

        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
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
