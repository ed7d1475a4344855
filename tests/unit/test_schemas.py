"""Every JSON schema we write (our topics' and the Foxglove types') declares its draft,
so a tool picks the validator the schema was written for: msgspec writes a tuple as
`prefixItems` with `items: false`, which a draft-07 validator reads as "no items"."""

import json

import jsonschema
import pytest

from contract import messages as m
from flightlog import foxglove as fx
from flightlog import upgrade


def _named_validator(schema: dict):
    cls = jsonschema.validators.validator_for(schema, default=None)
    assert cls is jsonschema.Draft202012Validator, schema.get("$schema")
    cls.check_schema(schema)
    return cls(schema)


@pytest.mark.parametrize("topic", sorted(m.TOPICS))
def test_every_topic_schema_declares_draft_2020_12(topic):
    schema = m.schema_of(topic)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    _named_validator(schema)


@pytest.mark.parametrize("name", sorted(fx.SCHEMAS))
def test_every_foxglove_schema_declares_draft_2020_12(name):
    _named_validator(fx.SCHEMAS[name])


def _footprint() -> m.GuidanceFootprint:
    return m.make(
        m.GuidanceFootprint,
        step=10,
        t_ns=1_000_000_000,
        alphas_deg=[20.0, 40.0],
        banks_deg=[0.0, 30.0],
        landing_lat_deg=[1.0, 2.0, 3.0, 4.0],
        landing_lon_deg=[5.0, 6.0, 7.0, 8.0],
        peak_load_g=[3.0, 4.0, 5.0, 6.0],
        flags=[0, 0, 0, 0],
        boundary=[(1.0, 5.0), (2.0, 6.0), (3.0, 7.0)],
        destination_lat_deg=2.5,
        destination_lon_deg=6.5,
        destination_inside=True,
        current_lat_deg=1.0,
        current_lon_deg=5.0,
        density_factor=1.0,
        trajectories=4,
        compute_ms=1.5,
    )


def test_a_footprint_validates_under_its_declared_draft_and_not_under_draft_07():
    schema = m.schema_of("guidance/footprint")
    doc = json.loads(m.encode(_footprint()))
    _named_validator(schema).validate(doc)
    # why the declaration matters: the draft-07 reading of the same schema refuses it
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft7Validator(schema).validate(doc)


def test_a_v1_sim_status_reads_as_v2_with_no_late_controls_and_no_round_trip():
    v1 = {
        "schema_version": 1,
        "step": 5,
        "t_ns": 100_000_000,
        "clock": "realtime",
        "rate_hz": 50.0,
        "paused": False,
        "overruns": 0,
        "jitter_p50_ms": 0.1,
        "jitter_p99_ms": 0.3,
        "jitter_max_ms": 0.5,
        "real_time_factor": 1.0,
        "controls_accepted": 5,
        "controls_rejected": 0,
        "controls_clamped": 0,
        "rejected_by_reason": {},
        "pilot_id": "pilot-1",
        "pilots": ["pilot-1"],
        "pilot_silent": False,
    }
    msg, old = upgrade.decode("sim/status", json.dumps(v1).encode())
    assert old == 1 and msg.schema_version == m.TOPICS["sim/status"].version == 2
    assert msg.controls_late == 0 and msg.round_trip_p50_ms is None
