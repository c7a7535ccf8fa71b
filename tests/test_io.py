"""pyomo_ucav.io: result files written whole or not at all, in JSON types."""

import json
import math
import os
import re

import numpy as np
import pytest

from pyomo_ucav.io import FORMAT, NonFiniteValue, read_json, to_jsonable, write_json


def test_a_document_that_cannot_be_written_keeps_the_old_file(tmp_path):
    p = write_json(tmp_path / "r.json", {"a": 1})
    with pytest.raises(TypeError):
        write_json(p, {"a": object()})
    assert json.loads(p.read_text())["a"] == 1
    assert [q.name for q in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


def test_a_non_finite_number_is_refused_naming_the_file_and_field_and_nothing_is_written(tmp_path):
    """JSON has no NaN or infinity, and a NaN in a result is a value never computed: the
    writer refuses it, naming the file and the field, and the old file stays as it was."""
    p = write_json(tmp_path / "r.json", {"a": 1})
    for bad, field in (
        ({"replans": [{"ok": 1.0}, {"nlp_objective": float("nan")}]}, "replans[1].nlp_objective"),
        ({"y": np.array([1.0, np.inf])}, "y[1]"),
        ({"m": {"x": np.float64(-np.inf)}}, "m.x"),
    ):
        with pytest.raises(NonFiniteValue, match=r"r\.json: field '%s' is" % re.escape(field)) as err:
            write_json(p, bad)
        assert err.value.field == field
        assert json.loads(p.read_text())["a"] == 1
    assert [q.name for q in tmp_path.iterdir()] == ["r.json"]


def test_numbers_round_trip_and_null_is_asked_for_explicitly(tmp_path):
    """Finite numpy values are written as JSON numbers; None is null; a table that has no
    value for a failed run asks for null (``nonfinite='null'``), never the NaN token."""
    doc = {"x": None, "y": np.array([1.0, 2.5]), "z": np.float64(2.5), "n": np.int64(3), "b": np.bool_(True)}
    back = read_json(write_json(tmp_path / "r.json", doc))
    assert back["format"] == FORMAT
    assert back["x"] is None and back["y"] == [1.0, 2.5] and back["z"] == 2.5 and back["n"] == 3 and back["b"] is True
    assert to_jsonable({"obj": [1.0, math.nan]}, nonfinite="null") == {"obj": [1.0, None]}
    assert "NaN" not in json.dumps(to_jsonable(np.array([np.nan, np.inf]), nonfinite="null"))
    with pytest.raises(ValueError, match="nonfinite"):
        to_jsonable(1.0, nonfinite="skip")


def test_a_file_of_another_format_is_refused(tmp_path):
    p = tmp_path / "other.json"
    p.write_text(json.dumps({"format": "something/1"}))
    with pytest.raises(ValueError, match="not a pyomo_ucav result file"):
        read_json(p)


def test_result_file_has_the_permissions_of_other_outputs(tmp_path):
    """The atomic write's temporary file is 0600; the result must not keep that."""
    mask = os.umask(0o022)
    try:
        p = write_json(tmp_path / "r.json", {"a": 1})
        other = tmp_path / "figure.png"
        other.write_bytes(b"x")
        assert (p.stat().st_mode & 0o777) == (other.stat().st_mode & 0o777) == 0o644
    finally:
        os.umask(mask)
