"""Messages between agents: round trip, and the inbox's refusals (malformed, out of order, stale)."""

import json

import pytest

from pyomo_ucav.messages import VERSION, Inbox, Message, MessageError


def msg(seq, sender="leader", sent_at=100.0, kind="plan", **body):
    return Message(kind, sender, seq, sent_at, body).to_json()


def test_round_trip_and_field_errors():
    m = Message.from_json(msg(3, x=[1.0, 2.0]))
    assert (m.kind, m.sender, m.seq, m.sent_at, m.body, m.version) == (
        "plan",
        "leader",
        3,
        100.0,
        {"x": [1.0, 2.0]},
        VERSION,
    )
    doc = json.loads(msg(1))
    for field, bad, text in [
        ("seq", "1", "field 'seq' must be int"),
        ("sent_at", None, "field 'sent_at' must be float"),
        ("version", VERSION + 1, "this receiver reads version"),
        ("body", [], "field 'body' must be dict"),
    ]:
        with pytest.raises(MessageError, match=text):
            Message.from_json(json.dumps({**doc, field: bad}))
    with pytest.raises(MessageError, match="field 'kind' missing"):
        Message.from_json(json.dumps({k: v for k, v in doc.items() if k != "kind"}))
    with pytest.raises(MessageError, match="unknown field"):
        Message.from_json(json.dumps({**doc, "extra": 1}))
    with pytest.raises(MessageError, match="not JSON"):
        Message.from_json("{plan")
    with pytest.raises(ValueError):  # NaN is not JSON: refused when sending
        Message("plan", "a", 1, float("nan")).to_json()


def test_inbox_keeps_the_last_valid_message_and_logs_refusals(caplog):
    box = Inbox("follower", max_age_s=60.0)
    assert box.accept(msg(1, v=1), now=110.0).body == {"v": 1}
    assert box.accept(msg(1, v=2), now=110.0) is None  # repeated
    assert box.accept(msg(0, v=3), now=110.0) is None  # out of order
    assert box.accept(msg(5, sent_at=10.0, v=4), now=110.0) is None  # 100 s old: stale
    assert box.accept("{not a message", now=110.0) is None
    assert box.accept(msg(2, sender="other"), now=110.0) is not None  # its own sequence
    assert box.latest("leader").body == {"v": 1}  # refusals replaced nothing
    reasons = [r for r, _ in box.refused]
    assert reasons[0].startswith("out of order: leader seq 1 after seq 1")
    assert reasons[1].startswith("out of order: leader seq 0")
    assert reasons[2].startswith("stale: leader seq 5") and reasons[3].startswith("malformed")
    assert "follower refused a message: stale" in caplog.text
    assert box.accept(msg(6, sent_at=109.0, v=5), now=110.0).body == {"v": 5}
