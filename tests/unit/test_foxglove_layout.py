"""The shipped Foxglove layout (flightlog/foxglove_layout.json) fits the session: its
topics are channels of the MCAP and of the live server (`reentry foxglove`), and every
plotted field is in its topic's schema, so the same file shows both."""

import json
from importlib.resources import files

from contract import messages as M
from flightlog import foxglove as fx

CHANNELS = set(M.TOPICS) | set(fx.TOPICS)


def _layout() -> dict:
    return json.loads(files("flightlog").joinpath("foxglove_layout.json").read_text())


def test_the_layout_has_a_map_plots_raw_messages_and_the_log():
    panels = _layout()["configById"]
    assert {k.split("!")[0] for k in panels} == {"map", "Plot", "RawMessages", "RosOut"}
    assert panels["map!reentry"]["followTopic"] == "foxglove/vehicle"
    assert panels["RosOut!events"]["topicToRender"] == "foxglove/events"


def test_every_topic_and_field_of_the_layout_is_the_sessions():
    layout = _layout()
    placed = json.dumps(layout["layout"])
    for key, cfg in layout["configById"].items():
        assert key in placed, f"{key} is configured but not placed"
        for path in [p["value"] for p in cfg.get("paths", [])]:
            topic, field = path.split(".", 1)
            assert topic in M.TOPICS, (key, path)
            schema = M.schema_of(topic)
            assert field in schema["$defs"][M.TOPICS[topic].type.__name__]["properties"], path
        for k in ("topicPath", "topicToRender", "followTopic"):
            if k in cfg:
                assert cfg[k] in CHANNELS, (key, cfg[k])
        for topic in cfg.get("topicColors", {}):
            assert topic in CHANNELS, (key, topic)
