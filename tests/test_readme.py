"""The README's Python blocks run as written."""
import re
from pathlib import Path

from .conftest import requires_cyipopt

README = Path(__file__).resolve().parents[1] / "README.md"


@requires_cyipopt
def test_readme_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python block"
    for code in blocks:
        ns = {}
        exec(compile(code, str(README), "exec"), ns)
    assert ns["res"].ok and abs(ns["res"].objective - 0.5472429748740438) < 1e-8
