"""Result files: one self-describing JSON document, written atomically.

``write_json(path, doc)`` serialises numpy arrays and scalars, writes to a
temporary file in the same directory and renames it over ``path``, so a
reader sees the whole file or none of it.

JSON has no NaN or infinity. A result file refuses them: a NaN in a result is a
value that was never computed, and writing it as null would pass it off as a
result. :func:`write_json` raises :class:`NonFiniteValue` naming the file and the
field (``replans[4].nlp_objective``) before anything is written; a producer writes
None where a value does not exist (a failed window's objective, the separation of
a formation of one). Tables of a study, where a failed run has no objective, ask
for null explicitly (``to_jsonable(doc, nonfinite="null")``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_json", "read_json", "to_jsonable", "measured", "NonFiniteValue"]

FORMAT = "pyomo_ucav.result/1"


class NonFiniteValue(ValueError):
    """A NaN or infinity where a result file needs a number; ``field`` says where."""

    def __init__(self, field: str, value: float, path=None):
        self.field, self.value, self.path = field, value, path
        where = "%s: " % path if path is not None else ""
        super().__init__(
            "%sfield '%s' is %r: a result holds numbers, and None where a value does not exist" % (where, field, value)
        )


def measured(value):
    """``value`` as a float, or None when it is not a finite number (nothing was there to
    measure: the smallest separation of a formation of one, a failed solve's objective)."""
    if value is None:
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def to_jsonable(obj, nonfinite: str = "refuse", _where: str = ""):
    """Convert arrays, numpy scalars, dataclasses and paths into JSON types (an object
    with an ``as_record()`` method as what that returns).

    ``nonfinite``: ``'refuse'`` raises :class:`NonFiniteValue` at a NaN or infinity,
    ``'null'`` writes it as None (module doc).
    """
    if nonfinite not in ("refuse", "null"):
        raise ValueError("nonfinite must be 'refuse' or 'null', got %r" % (nonfinite,))
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if math.isfinite(v):
            return v
        if nonfinite == "null":
            return None
        raise NonFiniteValue(_where.lstrip("."), v)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if callable(getattr(obj, "as_record", None)) and not isinstance(obj, type):
        return to_jsonable(obj.as_record(), nonfinite, _where)  # its own result-file data
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj), nonfinite, _where)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, nonfinite, "%s.%s" % (_where, k)) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(x, nonfinite, "%s[%d]" % (_where, i)) for i, x in enumerate(obj)]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path, doc: dict) -> Path:
    """Write ``doc`` (with a ``format`` tag) to ``path`` atomically; a NaN or infinity in
    it raises :class:`NonFiniteValue` naming ``path`` and the field, and nothing is written."""
    path = Path(path)
    try:
        body = to_jsonable(doc)
    except NonFiniteValue as err:
        raise NonFiniteValue(err.field, err.value, path) from None
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps({"format": FORMAT, **body}, indent=1, allow_nan=False)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would outlive the rename
        with os.fdopen(fd, "w") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def read_json(path) -> dict:
    """Read a result file written by :func:`write_json`."""
    with open(path) as fh:
        doc = json.load(fh)
    if doc.get("format") != FORMAT:
        raise ValueError("%s is not a pyomo_ucav result file (format %r)" % (path, doc.get("format")))
    return doc
