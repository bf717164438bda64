import csv

import pytest
from tone_flights import tone_flight

from propwatch.errors import InputNotFoundError
from propwatch.flightfile import write_flight
from propwatch.replay.scan import COLUMNS, ScanRow, scan, write_csv


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """Three good flight files, a truncated one, a text file; in a nested folder."""
    root = tmp_path_factory.mktemp("fleet")
    (root / "sub").mkdir()
    write_flight(tone_flight("asymmetric:0:15@1", seed=60, duration=8.0), root / "a_damaged.mcap")
    write_flight(tone_flight("none", seed=61, duration=8.0), root / "b_healthy.mcap")
    good = write_flight(tone_flight("none", seed=62, duration=8.0), root / "sub" / "c_healthy.mcap")
    (root / "d_truncated.mcap").write_bytes(good.read_bytes()[:3000])
    (root / "e_notes.txt").write_text("not a log\n")
    (root / ".hidden").write_text("skipped\n")
    return root


def test_scan_rows_for_good_files_and_reasons_for_bad(fleet, tiny_model_file):
    rows = scan([fleet], model=tiny_model_file, jobs=1)
    names = [r.path.split("/")[-1] for r in rows]
    # e_notes.txt is not a log (convert skips it too); sub/ comes after the files beside it
    assert names == ["a_damaged.mcap", "b_healthy.mcap", "d_truncated.mcap", "c_healthy.mcap"]
    by = dict(zip(names, rows))
    assert by["a_damaged.mcap"].verdict == "damaged" and by["a_damaged.mcap"].family == "sym_asym"
    assert by["b_healthy.mcap"].verdict == "healthy" and by["c_healthy.mcap"].verdict == "healthy"
    assert all(by[n].ok and by[n].n_windows > 40 for n in ("a_damaged.mcap", "b_healthy.mcap", "c_healthy.mcap"))
    assert "truncated" in by["d_truncated.mcap"].error and by["d_truncated.mcap"].verdict is None


def test_pool_and_dask_cluster_give_the_same_rows(fleet, tiny_model_file):
    from distributed import LocalCluster

    local = scan([fleet], model=tiny_model_file, jobs=1)
    pooled = scan([fleet], model=tiny_model_file, jobs=2)
    assert pooled == local
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        seen = []
        clustered = scan([fleet], model=tiny_model_file, cluster=cluster.scheduler_address,
                         progress=lambda step, f: seen.append((step, f)))
    assert clustered == local
    assert seen == [("scan", (k + 1) / len(local)) for k in range(len(local))]


def test_csv_report(tmp_path):
    rows = [ScanRow(path="x.ulg", verdict="damaged", rotor=1, cut_sum_mm=float("nan")), ScanRow(path="y", error="bad, file")]
    out = write_csv(rows, tmp_path / "r.csv")
    got = list(csv.DictReader(out.open()))
    assert list(got[0]) == list(COLUMNS)
    assert got[0]["verdict"] == "damaged" and got[0]["rotor"] == "1" and got[0]["cut_sum_mm"] == ""
    assert got[1]["error"] == "bad, file"


def test_missing_inputs(tmp_path, tiny_model_file):
    with pytest.raises(InputNotFoundError, match="nope"):
        scan([tmp_path / "nope"], model=tiny_model_file)
    with pytest.raises(InputNotFoundError, match="no logs found under"):
        scan([tmp_path], model=tiny_model_file)
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(InputNotFoundError, match="no logs found under"):  # a file no reader takes is not a log
        scan([tmp_path], model=tiny_model_file)
    (tmp_path / "f.ulg").write_text("x")
    with pytest.raises(InputNotFoundError, match="model file"):
        scan([tmp_path], model=tmp_path / "missing.pwm")
