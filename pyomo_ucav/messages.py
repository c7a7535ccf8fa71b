"""Versioned messages between planning agents, and an inbox that refuses bad ones.

What an agent sends (paper section 2: tasks from the general control agent,
plans from the leader and the followers) is a :class:`Message`: format
``VERSION``, ``kind``, ``sender``, a sequence number per sender, the sender's
time of sending, and a JSON body (a plan carries its
:class:`~pyomo_ucav.mission.MissionTrajectory`, ``to_dict``). Serialised as
one JSON text, so agents can run in separate processes or machines.

:class:`Inbox` keeps, per sender, the last valid message, and refuses with a
logged reason (and a record in ``refused``): text that is not a message of
this version (malformed), a sequence number not above the last accepted from
that sender (out of order or repeated), and a message older than ``max_age_s``
at the receiver's clock (stale). A refusal never replaces what was kept.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field

logger = logging.getLogger("pyomo_ucav")

__all__ = ["VERSION", "Message", "MessageError", "Inbox"]

#: message format version; a receiver refuses any other
VERSION = 1
_FIELDS = {"version": int, "kind": str, "sender": str, "seq": int, "sent_at": float, "body": dict}


class MessageError(ValueError):
    """A text that is not a valid message; the text says which field."""


@dataclass(frozen=True)
class Message:
    """One message (module doc). ``sent_at`` in the sender's clock [s]."""

    kind: str
    sender: str
    seq: int
    sent_at: float
    body: dict = field(default_factory=dict)
    version: int = VERSION

    def to_json(self) -> str:
        return json.dumps(
            {
                "version": self.version,
                "kind": self.kind,
                "sender": self.sender,
                "seq": self.seq,
                "sent_at": self.sent_at,
                "body": self.body,
            },
            allow_nan=False,
        )

    @classmethod
    def from_json(cls, text) -> "Message":
        """Parse and validate; :class:`MessageError` naming the field otherwise."""
        try:
            doc = json.loads(text)
        except (TypeError, ValueError) as err:
            raise MessageError("not JSON: %s" % err) from None
        if not isinstance(doc, dict):
            raise MessageError("not a JSON object")
        for name, kind in _FIELDS.items():
            if name not in doc:
                raise MessageError("field %r missing" % name)
            value = doc[name]
            ok = (
                (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value))
                if kind is float
                else (isinstance(value, kind) and not (kind is int and isinstance(value, bool)))
            )
            if not ok:
                raise MessageError("field %r must be %s, got %r" % (name, kind.__name__, value))
        if doc["version"] != VERSION:
            raise MessageError("field 'version' is %r; this receiver reads version %d" % (doc["version"], VERSION))
        unknown = sorted(set(doc) - set(_FIELDS))
        if unknown:
            raise MessageError("unknown field(s) %s" % ", ".join(unknown))
        return cls(doc["kind"], doc["sender"], doc["seq"], float(doc["sent_at"]), doc["body"])


class Inbox:
    """Per sender, the last valid message (module doc)."""

    def __init__(self, owner: str, max_age_s: float | None = None):
        self.owner, self.max_age_s = owner, max_age_s
        self._last: dict = {}
        self.refused: list = []  # (reason, text prefix)

    def accept(self, text, now: float | None = None) -> Message | None:
        """The message if accepted, else None (the reason logged and kept in ``refused``)."""
        try:
            msg = Message.from_json(text)
        except MessageError as err:
            return self._refuse("malformed: %s" % err, text)
        last = self._last.get(msg.sender)
        if last is not None and msg.seq <= last.seq:
            return self._refuse("out of order: %s seq %d after seq %d" % (msg.sender, msg.seq, last.seq), text)
        if self.max_age_s is not None and now is not None and now - msg.sent_at > self.max_age_s:
            return self._refuse(
                "stale: %s seq %d sent at %.2f s, %.2f s old (max %.2f s)"
                % (msg.sender, msg.seq, msg.sent_at, now - msg.sent_at, self.max_age_s),
                text,
            )
        self._last[msg.sender] = msg
        return msg

    def latest(self, sender: str) -> Message | None:
        """The last message accepted from ``sender``."""
        return self._last.get(sender)

    def _refuse(self, reason, text):
        logger.warning("%s refused a message: %s", self.owner, reason)
        self.refused.append((reason, str(text)[:80]))
        return None
