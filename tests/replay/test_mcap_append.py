import io
import struct

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from propwatch.errors import CorruptFileError
from propwatch.replay.mcap_append import NewChannel, append_channels


def generic_mcap(path, n=50):
    """An MCAP written by mcap's own writer (several small chunks, a metadata record)."""
    with path.open("wb") as f:
        w = Writer(f, chunk_size=256)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        cid = w.register_channel("/chatter", "cdr", sid)
        for i in range(n):
            w.add_message(cid, log_time=1_000 + 10 * i, data=b"\x00\x01\x00\x00" + bytes([i]), publish_time=1_000 + 10 * i)
        w.add_metadata("origin", {"k": "v"})
        w.finish()
    return path


def test_appended_channels_sit_beside_the_original_messages(tmp_path):
    src = generic_mcap(tmp_path / "src.mcap")
    extra = NewChannel("/extra", "std_msgs/msg/String", "string data", messages=[(1_005, b"a"), (1_105, b"b")])
    out = io.BytesIO()
    append_channels(src, out, [extra], {"added": {"x": "1"}})
    reader = make_reader(io.BytesIO(out.getvalue()))
    got = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=True)]
    assert [g for g in got if g[0] == "/chatter"] == [("/chatter", 1_000 + 10 * i, b"\x00\x01\x00\x00" + bytes([i])) for i in range(50)]
    assert [g for g in got if g[0] == "/extra"] == [("/extra", 1_005, b"a"), ("/extra", 1_105, b"b")]
    assert got[1] == ("/extra", 1_005, b"a")  # merged in log-time order
    summary = reader.get_summary()
    assert summary.statistics.message_count == 52
    assert {m.name: m.metadata for m in reader.iter_metadata()} == {"origin": {"k": "v"}, "added": {"x": "1"}}
    data = src.read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)  # footer field
    data_end = summary_start - 13  # the DataEnd record before the summary
    assert out.getvalue()[:data_end] == data[:data_end]  # the original data section, byte for byte


def test_truncated_source_is_refused(tmp_path):
    src = generic_mcap(tmp_path / "src.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(src.read_bytes()[:-40])
    with pytest.raises(CorruptFileError, match="bad.mcap"):
        append_channels(bad, io.BytesIO(), [], {})
