"""pyomo_ucav.io: result files written whole or not at all, in JSON types."""

import json
import math
import os

import numpy as np
import pytest

from pyomo_ucav.io import FORMAT, read_json, to_jsonable, write_json


def test_a_document_that_cannot_be_written_keeps_the_old_file(tmp_path):
    p = write_json(tmp_path / "r.json", {"a": 1})
    with pytest.raises(TypeError):
        write_json(p, {"a": object()})
    assert json.loads(p.read_text())["a"] == 1
    assert [q.name for q in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


def test_non_finite_numbers_are_written_as_null_not_as_invalid_json(tmp_path):
    """JSON has no NaN or infinity: a value that is not a number is written as null (read back
    as None), never as the non-standard NaN token other readers refuse."""
    doc = {"x": float("nan"), "y": np.array([1.0, np.inf, -np.inf]), "z": np.float64(2.5), "n": np.int64(3)}
    p = write_json(tmp_path / "r.json", doc)
    text = p.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = read_json(p)
    assert back["format"] == FORMAT
    assert back["x"] is None and back["y"] == [1.0, None, None] and back["z"] == 2.5 and back["n"] == 3
    assert to_jsonable(math.nan) is None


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
