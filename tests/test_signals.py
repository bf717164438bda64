"""SIGINT and SIGTERM: one 'interrupted' line, exit 130 / 143, no temporary file, no worker left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from propwatch.flightfile import write_flight

from tone_flights import tone_flight


def _start(*args: str | Path, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "propwatch", *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(path_test, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not path_test():
        assert time.monotonic() < end, "the command never got going"
        time.sleep(0.1)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_replay_says_so_and_leaves_nothing(signum, tmp_path, tiny_model_file) -> None:
    flight = write_flight(tone_flight("asymmetric:0:15@1", seed=80, duration=20.0), tmp_path / "f.mcap")
    p = _start("replay", flight, "--model", tiny_model_file, "--speed", "1", "--jsonl", "out.jsonl", "--rrd", "out.rrd",
               cwd=tmp_path)
    _wait_for(lambda: any(x.name.startswith(".out.jsonl.") for x in tmp_path.iterdir()))  # writing has started
    time.sleep(1.0)
    p.send_signal(signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signum, err
    assert [line for line in err.splitlines() if line.strip()] == [f"interrupted ({signal.Signals(signum).name})"]
    assert sorted(x.name for x in tmp_path.iterdir()) == ["f.mcap"]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the worker processes")
def test_an_interrupted_scan_ends_its_workers(tmp_path, tiny_model_file) -> None:
    for i in range(12):
        write_flight(tone_flight("none", seed=90 + i, duration=30.0), tmp_path / f"f{i}.mcap")
    p = _start("scan", tmp_path, "--model", tiny_model_file, "--jobs", "2", cwd=tmp_path)

    def children() -> list[int]:
        found = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == p.pid:  # the parent's pid
                found.append(int(stat.parent.name))
        return found

    _wait_for(lambda: len(children()) >= 2)
    workers = children()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143 and "interrupted (SIGTERM)" in err
    time.sleep(0.5)
    alive = [w for w in workers if os.path.exists(f"/proc/{w}") and "zombie" not in Path(f"/proc/{w}/status").read_text().lower()]
    assert not alive, alive
