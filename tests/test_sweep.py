"""pyomo-ucav sweep: studies on a Dask LocalCluster, reproducible, resumable, nothing lost."""

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from pyomo_ucav import cli, sweep

from .conftest import requires_cyipopt

DATA = Path(__file__).resolve().parent / "data"
pytest.importorskip("dask.distributed", reason=sweep.INSTALL_HINT)


def study_file(tmp_path, text=None):
    for name in ("toy_scenario.toml", "toy_plan_model.py"):
        shutil.copy(DATA / name, tmp_path / name)
    p = tmp_path / "study.toml"
    p.write_text(text if text is not None else (DATA / "toy_study.toml").read_text())
    return p


def test_expansion_is_the_grid_times_the_draws_and_reproducible_from_the_seed(tmp_path):
    study = sweep.load_study(study_file(tmp_path))
    runs = sweep.expand(study)
    assert len(runs) == 3 * 2 and [r.id for r in runs] == ["r%04d" % i for i in range(1, 7)]
    assert [r.values["problem.T"] for r in runs] == [0.5, 0.5, 1.0, 1.0, 99.0, 99.0]
    assert {r.values["mesh.intervals"] for r in runs} <= {2, 3}
    assert [r.values for r in sweep.expand(study)] == [r.values for r in runs]
    # common random numbers: every grid point gets the same draws, those of the study without the grid
    by_point = {}
    for r in runs:
        by_point.setdefault(r.values["problem.T"], []).append(r.values["mesh.intervals"])
    assert len(set(map(tuple, by_point.values()))) == 1
    alone = dataclasses.replace(study, vary=[v for v in study.vary if "values" not in v])
    assert [r.values["mesh.intervals"] for r in sweep.expand(alone)] == by_point[0.5]
    study.seed = 12
    draws = [
        [r.values["mesh.intervals"] for r in sweep.expand(s)] for s in (study, sweep.load_study(study_file(tmp_path)))
    ]
    assert draws[0] != draws[1] or len(set(draws[1])) == 1


@pytest.mark.parametrize(
    "edit, message",
    [
        (('command = "plan"', 'command = "fly"'), "field 'study.command': must be one of plan, online"),
        (('base = "toy_scenario.toml"', 'base = "nowhere.toml"'), "field 'study.base': scenario file"),
        (('field = "problem.T"', 'field = "problem.Tf"'), "field 'vary[0].field': 'problem.Tf' is not a field"),
        (("draws = 2\n", ""), "field 'study.draws': random [[vary]] fields need draws >= 1"),
        (("seed = 11", "seed = 11\nworkers = 3"), "field 'study.workers': unknown key"),
    ],
)
def test_bad_study_files_name_the_field(tmp_path, edit, message):
    text = (DATA / "toy_study.toml").read_text().replace(*edit)
    with pytest.raises(sweep.StudyError) as err:
        sweep.load_study(study_file(tmp_path, text))
    assert message in str(err.value) and "study.toml" in str(err.value)


@requires_cyipopt
def test_interrupted_study_resumes_without_losing_or_redoing_runs(tmp_path, capsys):
    path = study_file(tmp_path)
    out = tmp_path / "runs"
    # "interrupted": only two runs were done
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "2", "--limit", "2", "--quiet"]) == 0
    first = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("r*/status.json")}
    assert sorted(first) == ["r0001", "r0002"]
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    printed = capsys.readouterr().out
    assert "6 runs, 2 done before (skipped), 4 to run" in printed and "dashboard" in printed
    docs = sweep.collect(out)
    assert sorted(docs) == ["r%04d" % i for i in range(1, 7)]
    assert {k: (out / k / "status.json").stat().st_mtime_ns for k in first} == first  # not redone
    status = {k: d["status"] for k, d in docs.items()}
    # T = 99 is out of the toy model's range: refused by its scenario check, recorded as failed
    assert [status[k] for k in ("r0005", "r0006")] == ["failed", "failed"]
    assert all(status[k] == "ok" for k in ("r0001", "r0002", "r0003", "r0004"))
    assert "problem.T' must be a number in (0, 10]" in docs["r0005"]["message"]
    for k in ("r0001", "r0003"):
        res = json.loads((out / k / "out" / "result.json").read_text())
        assert res["objective"] == pytest.approx(docs[k]["objective"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"] == {"ok": 4, "failed": 2, "error": 0, "timeout": 0, "pending": 0}
    rates = {r["value"]: (r["ok"], r["runs"]) for r in summary["per_value"]["problem.T"]}
    assert rates == {0.5: (2, 2), 1.0: (2, 2), 99.0: (0, 2)}
    by_mesh = {r["value"]: (r["ok"], r["runs"]) for r in summary["per_value"]["mesh.intervals"]}
    assert {k: v for k, v in by_mesh.items() if v[1]} == {
        n: (
            sum(d["status"] == "ok" and d["values"]["mesh.intervals"] == n for d in docs.values()),
            sum(d["values"]["mesh.intervals"] == n for d in docs.values()),
        )
        for n in {d["values"]["mesh.intervals"] for d in docs.values()}
    }
    assert sum(v[1] for v in by_mesh.values()) == 6
    for name in ("summary.md", "summary.png", "summary_parameters.png"):
        assert (out / name).stat().st_size > 0, name


def test_random_fields_are_summarised_in_quantile_bins(tmp_path):
    """Each run in exactly one bin of each component; the bins' counts and worst margins are
    those of their runs."""
    import numpy as np

    rng = np.random.default_rng(3)
    study = sweep.Study(
        path=tmp_path / "s.toml",
        name="s",
        base=tmp_path / "b.toml",
        command="online",
        seed=1,
        draws=40,
        vary=[{"field": "a.t", "uniform": [0.0, 10.0]}, {"field": "a.xy", "uniform": [[0, 0], [5, 5]]}],
    )
    docs = {}
    for i in range(40):
        t, xy = float(rng.uniform(0, 10)), [float(v) for v in rng.uniform(0, 5, 2)]
        docs["r%04d" % i] = {
            "status": "ok" if t < 5 else "failed",
            "values": {"a.t": t, "a.xy": xy},
            "wall_time_s": 1.0,
            "min_zone_clearance_km": 5.0 - t,
        }
    groups = dict(sweep._parameter_groups(study, docs))
    assert sorted(groups) == ["a.t", "a.xy[0]", "a.xy[1]"]
    for label, bins in groups.items():
        assert len(bins) == sweep.RANDOM_BINS
        members = [id(d) for _, sel in bins for d in sel]
        assert sorted(members) == sorted(id(d) for d in docs.values())  # each run once
    for _, sel in groups["a.t"]:
        row = sweep._group_row(sel)
        assert row["runs"] == len(sel) == 10
        assert row["ok"] == sum(d["values"]["a.t"] < 5 for d in sel)
        assert row["min_zone_clearance_km"] == pytest.approx(5.0 - max(d["values"]["a.t"] for d in sel))
    sweep._plot_parameters(study, docs, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 0


def test_a_run_past_its_time_limit_is_recorded_as_timeout(tmp_path):
    text = (DATA / "toy_study.toml").read_text().replace("time_limit_s = 120", "time_limit_s = 0.05")
    study = sweep.load_study(study_file(tmp_path, text))
    docs = sweep.run_study(study, tmp_path / "runs", workers=1, limit=1, progress=False)
    assert list(docs) == ["r0001"] and docs["r0001"]["status"] == "timeout"
    assert "time limit of 0.05 s" in docs["r0001"]["message"]


def test_the_example_studies_load_and_expand():
    root = DATA.parents[1] / "examples" / "studies"
    popup = sweep.load_study(root / "popup_threats.toml")
    runs = sweep.expand(popup)
    assert len(runs) == 200 and popup.command == "online"
    assert all(2.0 <= r.values["events[0].threats[0].position_km"][0] <= 27.0 for r in runs)
    node = sweep.expand(sweep.load_study(root / "node_ranges_case1.toml"))
    assert [(r.values["mesh.node_range"], r.values["mesh.degree"]) for r in node] == [
        ([2, 3], 2),
        ([3, 5], 3),
        ([5, 8], 5),
        ([8, 12], 8),
    ]
