"""docs/foxglove-layout.json and docs/plotjuggler-layout.xml: every series they plot is a field of
a flight file written by ``replay --mcap-out``, and together they cover the IMU, the commands,
the estimates and the events."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from .conftest import tone_flight

DOCS = Path(__file__).resolve().parents[2] / "docs"
TOPICS = {"/imu", "/torque_setpoint", "/thrust_setpoint", "/motors", "/propwatch/estimate", "/propwatch/event"}


@pytest.fixture(scope="module")
def messages(tiny_model, tmp_path_factory) -> dict[str, object]:
    """The first message of each topic of a replay's --mcap-out file, decoded."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from propwatch.replay.engine import Replayer
    from propwatch.replay.sinks import McapSink

    out = tmp_path_factory.mktemp("mcap") / "out.mcap"
    Replayer(tone_flight("asymmetric:0:15@1", seed=11, duration=6.0), tiny_model, speed="max", sinks=[McapSink(out)]).run()
    first: dict[str, object] = {}
    with open(out, "rb") as f:
        for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            first.setdefault(channel.topic, decoded)
    assert TOPICS <= set(first), sorted(first)
    return first


def field(message: object, parts: list[str]) -> object:
    """``message.a.b[2]`` from ``["a", "b[2]"]`` (AttributeError or IndexError when it has none)."""
    value = message
    for part in parts:
        name, index = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part).groups()
        value = getattr(value, name)
        if index is not None:
            value = value[int(index)]
    return value


def foxglove_panels(node: object) -> list[str]:
    return [node] if isinstance(node, str) else foxglove_panels(node["first"]) + foxglove_panels(node["second"])


def test_every_foxglove_series_is_a_field_of_the_flight_file(messages):
    doc = json.loads((DOCS / "foxglove-layout.json").read_text())
    assert sorted(foxglove_panels(doc["layout"])) == sorted(doc["configById"])  # every panel placed once
    topics = set()
    for panel, config in doc["configById"].items():
        paths = [p["value"] for p in config.get("paths", [])] + ([config["topicPath"]] if "topicPath" in config else [])
        assert paths, panel
        for p in paths:
            topic, *parts = p.split(".")
            assert topic in messages, p
            value = field(messages[topic], parts)
            assert isinstance(value, float | int | str) if parts else True, p
            topics.add(topic)
    assert topics == TOPICS


def test_every_plotjuggler_curve_is_a_field_of_the_flight_file(messages):
    root = ET.parse(DOCS / "plotjuggler-layout.xml").getroot()
    curves = [c.get("name") for c in root.iter("curve")]
    assert len(curves) == 3 + 3 + 3 + 5 + 3 + 4 + 2 + 1
    topics = set()
    for name in curves:
        topic = max((t for t in messages if name.startswith(t + "/")), key=len)
        value = field(messages[topic], name[len(topic) + 1 :].split("/"))
        assert isinstance(value, float | int), name  # PlotJuggler plots numbers
        topics.add(topic)
    assert topics == TOPICS
    for splitter in root.iter("DockSplitter"):  # the counts and sizes PlotJuggler reads
        assert int(splitter.get("count")) == len(splitter) == len(splitter.get("sizes").split(";"))
