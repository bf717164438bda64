import os

import pytest

from propwatch.atomic import atomic_write


def test_published_file_gets_the_umask_permissions(tmp_path):
    old = os.umask(0o027)
    try:
        with atomic_write(tmp_path / "out.txt", "w", encoding="utf-8") as fh:
            fh.write("done")
    finally:
        os.umask(old)
    target = tmp_path / "out.txt"
    assert target.read_text() == "done"
    assert target.stat().st_mode & 0o777 == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_a_failed_write_leaves_neither_output_nor_temporary(tmp_path):
    (tmp_path / "out.bin").write_bytes(b"previous")
    with pytest.raises(RuntimeError):
        with atomic_write(tmp_path / "out.bin") as fh:
            fh.write(b"partial")
            raise RuntimeError("boom")
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]
    assert (tmp_path / "out.bin").read_bytes() == b"previous"
