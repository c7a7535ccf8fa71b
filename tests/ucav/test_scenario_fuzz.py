"""Property-based fuzzing of the scenario files (offline and online) with `hypothesis`.

Thousands of files mutated from the shipped scenarios (wrong types, missing and
unknown keys, out-of-range values, NaN and infinities, empty arrays, huge and
negative numbers, zones moved onto starts and targets, overlapping zones) are
written to disk and loaded: each one either loads or is refused with a
`ScenarioError` whose message names the file (and, unless the file is not TOML,
the field).  Anything else, a traceback, fails the test.  Files that load are
built into a model (offline), so a value that passes validation cannot crash
the model build either.
"""

import copy
import json
import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from models.ucav import ScenarioError, build_model, load_scenario
from models.ucav.online import load_online
from models.ucav.scenario import read_toml

from .conftest import SCENARIOS

OFFLINE = ("offline_case1", "offline_case2", "formation3")
ONLINE = ("online_case1", "online_case2")
BASE = {name: read_toml(SCENARIOS / f"{name}.toml") for name in OFFLINE + ONLINE}
# derandomized: the same files in every CI run; FUZZ_EXAMPLES=20000 (and a new seed per run with
# HYPOTHESIS_RANDOM=1) for a deeper local search
FUZZ = settings(
    max_examples=int(os.environ.get("FUZZ_EXAMPLES", 1500)),
    deadline=None,
    derandomize=not os.environ.get("HYPOTHESIS_RANDOM"),
    suppress_health_check=[HealthCheck.too_slow],
)


# ----------------------------------------------------------------------------- a TOML writer
def _value(v):
    """TOML text of a value, every table inline (the shipped files' structure is kept)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc):
    return "".join(f"{json.dumps(str(k))} = {_value(v)}\n" for k, v in doc.items())


def test_writer_round_trips_the_shipped_files(tmp_path):
    for name, doc in BASE.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(to_toml(doc))
        assert read_toml(path) == doc


# ----------------------------------------------------------------------------- mutations
def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


SCALARS = st.one_of(
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.text(max_size=6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 0.0, -0.0, 1e308, -1e308, 5e-324, 1e9, "", "2.0", "nan", "leader", "SAM-B"]),
)
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=4), st.dictionaries(st.text(max_size=4), SCALARS, max_size=2))
POSITIONS = [("vehicles", 0, "start"), ("vehicles", 1, "start"), ("vehicles", 0, "withdrawal")]


@st.composite
def mutated(draw, names):
    name = draw(st.sampled_from(names))
    doc = copy.deepcopy(BASE[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent, key = _get(doc, path[:-1]), path[-1]
        op = draw(st.sampled_from(["replace", "replace", "delete", "unknown", "scale", "empty", "onto"]))
        if op == "replace":
            parent[key] = draw(VALUES)
        elif op == "delete":
            del parent[key]
        elif op == "unknown" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["nodes", "typo_key", "x_m", ""]))] = draw(SCALARS)
        elif op == "scale" and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1, 0, 1e-9, 10, 1e6, 1e300]))
        elif op == "empty" and isinstance(parent[key], (list, dict)):
            parent[key] = type(parent[key])()
        elif op == "onto":  # a threat or target moved onto a start point or another threat
            threats = doc.get("threats", [])
            points = [
                tuple(t["position_km"][:2])
                for t in (threats if isinstance(threats, list) else [])
                if isinstance(t, dict) and isinstance(t.get("position_km"), list)
            ]
            for where in POSITIONS:
                try:
                    p = _get(doc, where)
                    points.append((p["x_km"], p["y_km"]))
                except (KeyError, IndexError, TypeError):
                    pass
            movable = [p for p in paths if p and p[-1] == "position_km"]
            if points and movable:
                target = _get(doc, draw(st.sampled_from(movable))[:-1])
                xy = list(draw(st.sampled_from(points)))
                if isinstance(target, dict) and isinstance(target.get("position_km"), list):
                    target["position_km"] = xy + target["position_km"][2:]
    return name, doc


def _check_refusal(exc, path, toml_ok):
    text = str(exc)
    assert text.startswith(str(path)), text
    if toml_ok:
        assert exc.field, text  # a field is named
        assert "Traceback" not in text


@FUZZ
@given(mutated(OFFLINE))
def test_offline_files_load_or_are_refused_with_file_and_field(case):
    _, doc = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(to_toml(doc))
        try:
            scn = load_scenario(path)
        except ScenarioError as exc:
            _check_refusal(exc, path, toml_ok=not exc.problem.startswith("not valid TOML"))
            return
        build_model(scn)  # what loads, builds


@FUZZ
@given(mutated(ONLINE))
def test_online_files_load_or_are_refused_with_file_and_field(case):
    _, doc = case
    if doc.get("offline") in ("offline_case1.toml", "offline_case2.toml"):
        doc["offline"] = str(SCENARIOS / doc["offline"])  # the shipped offline scenario, by absolute path
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "online.toml"
        path.write_text(to_toml(doc))
        try:
            load_online(path)
        except ScenarioError as exc:
            # an error inside the offline file it names is reported against that file
            _check_refusal(
                exc,
                exc.source if exc.source != str(path) else path,
                toml_ok=not exc.problem.startswith("not valid TOML"),
            )


@pytest.mark.parametrize("name", OFFLINE + ONLINE)
def test_a_shipped_file_rewritten_still_loads(tmp_path, name):
    doc = copy.deepcopy(BASE[name])
    if name in ONLINE:
        doc["offline"] = str(SCENARIOS / doc["offline"])
        path = tmp_path / "online.toml"
        path.write_text(to_toml(doc))
        load_online(path)
    else:
        path = tmp_path / "scenario.toml"
        path.write_text(to_toml(doc))
        load_scenario(path)
