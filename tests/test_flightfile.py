import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from propwatch.errors import CorruptFileError, InputNotFoundError, UnsupportedFormatError
from propwatch.flight import Flight, Source, Stream
from propwatch.flightfile import BLOCK_S, iter_blocks, read_flight, read_header, write_flight
from propwatch.hops import GROUND_KEY, ground_intervals
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS


def make_flight(n=600, fs=222.0, seed=0, vehicle="paper-quad", cmd_fs=None, optional=("torque", "thrust", "motors"),
                label="asymmetric:0:15@1", start_time=1.7e9, split_imu=False) -> Flight:
    rng = np.random.default_rng(seed)
    v = PRESETS[vehicle]
    t = np.arange(n) / fs + 0.003
    tc = t if cmd_fs is None else np.arange(int(n * cmd_fs / fs)) / cmd_fs + 0.001
    kw = {}
    if "torque" in optional:
        kw["torque"] = Stream(tc, rng.uniform(-1, 1, (len(tc), 3)))
    if "thrust" in optional:
        kw["thrust"] = Stream(tc, rng.uniform(0, 1, len(tc)))
    if "motors" in optional:
        kw["motors"] = Stream(tc, rng.uniform(0, 1, (len(tc), v.n_rotors)))
    if "attitude" in optional:
        q = rng.normal(size=(len(tc), 4))
        kw["attitude"] = Stream(tc, q / np.linalg.norm(q, axis=1, keepdims=True))
    tg = t + 0.0007 if split_imu else t
    return Flight(
        acc=Stream(t, rng.normal(0, 3, (n, 3)) + [0, 0, -9.81]),
        gyro=Stream(tg, rng.normal(0, 0.3, (n, 3))),
        start_time=start_time,
        vehicle=v,
        label=DamageLabel.parse(label) if label else None,
        source=Source("logs/x.ulg", "ulog", "propwatch.converters.ulog", {"acc": "sensor_combined"}),
        warnings=("torque logged at 50 Hz",),
        metadata={"IMU_GYRO_CUTOFF": 40.0},
        **kw,
    )


def assert_same_flight(a: Flight, b: Flight) -> None:
    assert set(a.streams()) == set(b.streams())
    for name, s in a.streams().items():
        r = getattr(b, name)
        assert len(r) == len(s), name
        np.testing.assert_allclose(r.t, s.t, atol=1e-6, rtol=0, err_msg=name)  # microsecond
        np.testing.assert_allclose(r.values, s.values, rtol=1e-6, atol=1e-6, err_msg=name)  # float32
    assert b.label == a.label
    assert b.vehicle == a.vehicle
    assert b.source == a.source
    assert b.warnings == a.warnings
    assert b.metadata == {**a.metadata, GROUND_KEY: ground_intervals(a).tolist()}  # written with the ground
    assert b.start_time == pytest.approx(a.start_time, abs=1e-6)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    n=st.integers(2, 4000),
    fs=st.sampled_from([4.0, 89.0, 222.0, 1000.0]),
    cmd_fs=st.sampled_from([None, 50.0, 290.0]),
    optional=st.sets(st.sampled_from(["torque", "thrust", "motors", "attitude"])),
    vehicle=st.sampled_from(["paper-quad", "hexa-x"]),
    label=st.sampled_from([None, "none", "symmetric:20:20@1", "longitudinal:30:30@2", "asymmetric:severity=10%@3"]),
    start_time=st.sampled_from([0.0, 1.7e9]),
    split_imu=st.booleans(),
)
def test_round_trip(tmp_path, n, fs, cmd_fs, optional, vehicle, label, start_time, split_imu):
    if cmd_fs is not None and int(n * cmd_fs / fs) < 1:
        cmd_fs = None
    f = make_flight(n, fs, cmd_fs=cmd_fs, optional=optional, vehicle=vehicle, label=label,
                    start_time=start_time, split_imu=split_imu)
    path = write_flight(f, tmp_path / "f.mcap")
    assert_same_flight(f, read_flight(path))


def test_files_decode_with_mcap_and_mcap_ros2(tmp_path):
    f = make_flight(3000, optional=("torque", "thrust", "motors", "attitude"))
    path = write_flight(f, tmp_path / "f.mcap")
    seen: dict[str, list] = {}
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        last = -1
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert message.log_time >= last
            last = message.log_time
            seen.setdefault(channel.topic, []).append(decoded)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert json.loads(meta["propwatch"]["label"])["text"] == "asymmetric:0:15@1"
    imu = seen["/imu"]
    assert len(imu) == len(f.acc)
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in imu])
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in imu])
    np.testing.assert_array_equal(acc, f.acc.values)
    np.testing.assert_array_equal(gyro, f.gyro.values)
    assert all(m.orientation_covariance[0] == -1 for m in imu)
    assert imu[0].header.frame_id == "base_link_frd"
    stamp = imu[5].header.stamp
    assert stamp.sec + stamp.nanosec * 1e-9 == pytest.approx(f.start_time + f.acc.t[5], abs=1e-6)
    torque = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in seen["/torque_setpoint"]])
    np.testing.assert_array_equal(torque, f.torque.values)
    thrust = np.array([m.thrust for m in seen["/thrust_setpoint"]])
    np.testing.assert_allclose(thrust, f.thrust.values[:, 0], rtol=1e-6)
    motors = np.array([m.outputs for m in seen["/motors"]])
    np.testing.assert_allclose(motors, f.motors.values, rtol=1e-6)
    quat = np.array([[m.quaternion.w, m.quaternion.x, m.quaternion.y, m.quaternion.z] for m in seen["/attitude"]])
    np.testing.assert_array_equal(quat, f.attitude.values)


def test_rerun_imports_the_imu(tmp_path):
    from rerun.chunk import RrdReader

    f = make_flight(700, optional=("torque",))
    path = write_flight(f, tmp_path / "f.mcap")
    rrd = tmp_path / "f.rrd"
    rerun = Path(sys.executable).with_name("rerun")
    subprocess.run([str(rerun), "mcap", "convert", str(path), "-o", str(rrd)], check=True, capture_output=True)
    rows = []
    for chunk in RrdReader(rrd).stream():
        if chunk.entity_path == "/imu" and not chunk.is_static:
            batch = chunk.to_record_batch()
            if "Scalars:scalars" in batch.schema.names:
                rows.extend(batch.column("Scalars:scalars").to_pylist())
    assert len(rows) == len(f.acc)
    values = np.array(rows)
    # Rerun logs the IMU as six scalars: angular velocity then linear acceleration.
    order = np.argsort(np.round(f.acc.t, 9))
    np.testing.assert_allclose(np.sort(values[:, 3]), np.sort(f.acc.values[order, 0]))
    np.testing.assert_allclose(np.sort(values[:, 0]), np.sort(f.gyro.values[:, 0]))


def test_streaming_reader_is_in_time_order_block_by_block(tmp_path):
    f = make_flight(int(222 * BLOCK_S * 2.5), cmd_fs=290.0)
    path = write_flight(f, tmp_path / "f.mcap")
    blocks = list(iter_blocks(path))
    assert len(blocks) == 3
    for _, block in blocks:
        assert block["acc"].t[-1] - block["acc"].t[0] < BLOCK_S
    ends = [max(s.t[-1] for s in block.values()) for _, block in blocks]
    starts = [min(s.t[0] for s in block.values()) for _, block in blocks]
    assert all(e < s for e, s in zip(ends, starts[1:]))  # blocks follow each other in time
    assert sum(len(block["acc"]) for _, block in blocks) == len(f.acc)
    header = read_header(path)
    assert header.label == f.label
    assert header.message_counts["/imu"] == len(f.acc)


def test_bad_inputs(tmp_path):
    with pytest.raises(InputNotFoundError):
        read_flight(tmp_path / "missing.mcap")
    text = tmp_path / "notes.mcap"
    text.write_text("not an mcap")
    with pytest.raises(UnsupportedFormatError, match="not an MCAP"):
        read_flight(text)
    good = write_flight(make_flight(3000), tmp_path / "good.mcap")
    data = good.read_bytes()
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptFileError, match="truncated"):
        read_flight(truncated)
    corrupt = tmp_path / "corrupt.mcap"
    mid = len(data) // 3
    corrupt.write_bytes(data[:mid] + bytes(200) + data[mid + 200 :])
    with pytest.raises(CorruptFileError):
        read_flight(corrupt)


def test_foreign_mcap_without_metadata_is_rejected(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        cid = w.register_channel("/chatter", "cdr", sid)
        w.add_message(cid, 1, b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", 1)
        w.finish()
    with pytest.raises(UnsupportedFormatError, match="not a propwatch flight"):
        read_flight(path)


def test_failed_write_leaves_no_output(tmp_path):
    class Boom(Exception):
        pass

    f = make_flight(100)
    target = tmp_path / "out.mcap"
    import propwatch.flightfile as ff

    original = ff.write_flight_to

    def failing(flight, fh):
        fh.write(b"partial")
        raise Boom()

    ff.write_flight_to = failing
    try:
        with pytest.raises(Boom):
            write_flight(f, target)
    finally:
        ff.write_flight_to = original
    assert list(tmp_path.iterdir()) == []
