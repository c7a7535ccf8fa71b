"""The README's Python blocks run as written (in one namespace, in order)."""

import re
from pathlib import Path

from .conftest import requires_cyipopt

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


@requires_cyipopt
def test_readme_python_blocks_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(ROOT))
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2, "README lost its python examples"
    ns = {}
    for code in blocks:
        exec(compile(code, str(README), "exec"), ns)
    assert ns["res"].ok and abs(ns["res"].objective - 0.5472429748740438) < 1e-8
    assert ns["hp"].converged and abs(ns["hp"].objective - 3.36206) < 1e-4
    assert (tmp_path / "runs" / "hp_mesh.png").stat().st_size > 10_000
