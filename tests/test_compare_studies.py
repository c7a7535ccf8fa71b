"""examples/studies/compare_studies.py: two study folders compared run by run."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("compare_studies", ROOT / "examples" / "studies" / "compare_studies.py")
cs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cs)


def _run(folder, name, status, windows):
    d = folder / name
    (d / "out").mkdir(parents=True)
    (d / "status.json").write_text(json.dumps({"status": status, "message": "" if status == "ok" else "breaks"}))
    if windows is not None:
        replans = [
            {
                "t0": t0,
                "accepted": used,
                "ipopt_iterations": 10,
                "wall_time_s": 1.0,
                "reason": None if used else "does not fly",
                "window": {"meshes": len(errors), "mesh_history": [{"max_error": e} for e in errors]},
            }
            for t0, used, errors in windows
        ]
        (d / "out" / "result.json").write_text(json.dumps({"replans": replans}))


def test_flips_moved_windows_and_error_ratios(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    _run(a, "r0001", "ok", [(10.0, True, [0.4, 0.1, 0.2])])  # grew at the last mesh: 2.0
    _run(b, "r0001", "failed", [(10.0, False, [0.4, 0.3])])
    _run(a, "r0002", "ok", [(5.0, True, [0.1]), (15.0, False, [0.5, 0.25])])
    _run(b, "r0002", "ok", [(5.0, False, [0.1]), (15.0, True, [0.5, 0.25])])
    _run(a, "r0003", "failed", None)  # refused before any solve
    _run(b, "r0003", "failed", None)
    _run(a, "r0004", "ok", [])  # only in a
    text = "\n".join(cs.compare(cs.load(a), cs.load(b), ("A", "B")))
    assert "3 runs in both; pass: A 2, B 1." in text
    assert "## Status differs (1)" in text and "**r0001**: A ok, B failed" in text
    assert "## Same status, other windows used (1)" in text and "\nr0002\n" in text
    used, refused = cs.largest_ratios(cs.load(a))
    assert used == [2.0] and refused == [0.5]
    assert "| used | 1 | 1 | 2.00 | 2.00 |" in text and "| not used | 1 | 0 | 0.50 | 0.50 |" in text


def test_a_missing_folder_is_refused(tmp_path, capsys):
    assert cs.main([str(tmp_path / "nope"), str(tmp_path)]) == 2
    assert "is not a folder" in capsys.readouterr().err
