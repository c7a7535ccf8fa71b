"""pyomo-ucav plan: the model-agnostic command line and its error messages."""

import pytest

from pyomo_ucav import cli
from pyomo_ucav.io import read_json

from .conftest import requires_cyipopt

TOY = "tests/data/toy_plan_model.py"


def scenario(tmp_path, body):
    p = tmp_path / "s.toml"
    p.write_text(body)
    return p


@requires_cyipopt
def test_plan_writes_one_complete_result_file(tmp_path, monkeypatch):
    monkeypatch.chdir(cli.Path(__file__).resolve().parents[1])
    s = scenario(tmp_path, '[model]\nmodule = "%s"\n[problem]\nT = 1.0\n' % TOY)
    out = tmp_path / "run"
    assert cli.main(["plan", str(s), "--out", str(out), "--quiet"]) == 0
    doc = read_json(out / "result.json")
    assert doc["status"] == "optimal"
    # mesh tolerance 1e-8 on the states bounds the objective error at this order
    assert doc["objective"] == pytest.approx(doc["model"]["optimum"], rel=1e-7)
    assert doc["mesh_tolerance_met"] is True
    assert doc["mesh_history"] and doc["scenario"].startswith("[model]")
    assert (out / "toy.txt").exists()
    assert not list(out.glob(".*.tmp"))  # atomic write leaves no temporary file


@pytest.mark.parametrize(
    "body, message",
    [
        ("[model\n", "not valid TOML"),
        ("[problem]\nT = 1\n", "model.module' is missing"),
        ('[model]\nmodule = "no_such_module_xyz"\n', "cannot import model.module"),
        ('[model]\nmodule = "json"\n', "lacks the plan protocol"),
        ('[model]\nmodule = "%s"\n[problem]\nT = 99\n' % TOY, "problem.T' must be a number in (0, 10]"),
    ],
)
def test_bad_scenarios_get_one_clear_line(tmp_path, monkeypatch, capsys, body, message):
    monkeypatch.chdir(cli.Path(__file__).resolve().parents[1])
    s = scenario(tmp_path, body)
    assert cli.main(["plan", str(s), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert message in err and str(s) in err or message in err
    assert not (tmp_path / "run" / "result.json").exists()


@pytest.mark.parametrize(
    "edit, message",
    [
        (("horizon_s = 15.0", "horizon_s = -1.0"), "horizon.horizon_s: value -1.0 is out of range"),
        (
            ("time_s = 10.0 ", "time_s = 500.0 "),
            "events[0].time_s: value 500.0 is out of range; allowed: inside the mission",
        ),
        (("[window]", "[window]\nnodes = 4"), "window.nodes: unknown key 'nodes'"),
        (("min_phase_s = 1.0 ", "min_phase_s = 8.0 "), "window.min_phase_s: value 8.0 is out of range"),
        (
            ('offline = "offline_case1.toml"', 'offline = "nowhere.toml"'),
            "offline: scenario file 'nowhere.toml' not found",
        ),
    ],
)
def test_bad_online_scenarios_get_one_clear_line(tmp_path, capsys, edit, message):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "models" / "scenarios"
    text = (
        (root / "online_case1.toml")
        .read_text()
        .replace('offline = "offline_case1.toml"', 'offline = "%s"' % (root / "offline_case1.toml"))
    )
    if edit[0].startswith("offline"):
        text = (root / "online_case1.toml").read_text()
    assert edit[0] in text
    path = tmp_path / "online.toml"
    path.write_text(text.replace(edit[0], edit[1]))
    assert cli.main(["online", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and message in err, err
    assert not (tmp_path / "out").exists()


def test_missing_file(tmp_path, capsys):
    assert cli.main(["plan", str(tmp_path / "nope.toml")]) == 2
    assert "no such scenario file" in capsys.readouterr().err


def test_model_module_is_found_from_any_directory(tmp_path):
    """`pyomo-ucav plan <repo>/models/scenarios/x.toml` run elsewhere finds `models.ucav`."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    scenario = root / "models" / "scenarios" / "offline_case1.toml"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the engine as installed
    code = (
        "from pathlib import Path; from pyomo_ucav.cli import load_model_module; "
        "m = load_model_module(Path(%r)); print(m.__name__, m.__file__)" % str(scenario)
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    name, path = proc.stdout.split()
    assert name == "models.ucav" and Path(path).resolve().is_relative_to(root)


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_interrupted_plan_leaves_no_result_and_says_so(tmp_path, sig):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pyomo_ucav.cli",
            "plan",
            str(root / "models" / "scenarios" / "offline_case1.toml"),
            "--out",
            str(out),
        ],
        cwd=root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(root)),
        # as from a terminal: a test run started in the background by a non-interactive shell
        # has SIGINT ignored, and its children would inherit that (the plan then ran to its end)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    header = proc.stdout.readline()  # the mesh report's header: inside the hp loop
    assert header.startswith("iter"), header
    time.sleep(1.0)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "no result file written" in err and "pyomo-ucav: ;" not in err  # the message says what stopped it
    assert not (out / "result.json").exists()
    assert not any(p.name.endswith(".tmp") for p in out.glob(".*")) if out.exists() else True


@requires_cyipopt
@pytest.mark.slow
def test_online_command_end_to_end(tmp_path):
    """`pyomo-ucav online` on online case 1: offline plan, windows, one result file, figures."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "models" / "scenarios"
    text = (root / "online_case1.toml").read_text()
    text = text.replace('offline = "offline_case1.toml"', 'offline = "%s"' % (root / "offline_case1.toml"))
    text = text.replace('offline_result = "runs/offline_case1/result.json"', 'offline_result = "none.json"')
    path = tmp_path / "online.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["online", str(path), "--out", str(out), "--quiet"]) == 0
    doc = read_json(out / "result.json")
    segs = doc["flown_segments"]
    assert segs[0]["t0"] == 0.0 and all(a["t1"] == b["t0"] for a, b in zip(segs, segs[1:]))
    assert segs[-1]["t1"] == pytest.approx(doc["checks"]["mission_end_s"])
    used = [k for k, r in enumerate(doc["replans"]) if r["accepted"]]
    assert used and {s["window"] for s in segs if s["window"] is not None} <= set(used)
    for k in used:  # every used window's polynomials are in the file
        sol = doc["replans"][k]["window"]["solution"]
        assert sol["phases"][0]["t0"] == pytest.approx(doc["replans"][k]["t0"])
    assert doc["checks"]["envelope_failures"] == [] and doc["executed"]["t"][-1] == pytest.approx(segs[-1]["t1"])
    assert len(doc["figures"]) == 4 and all(Path(f).stat().st_size > 20_000 for f in doc["figures"])
