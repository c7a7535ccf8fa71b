"""What every benchmark report ends with: the machine and its load, then the file written whole."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def machine_line() -> str:
    """Architecture, cores, Python and the load averages (1, 5, 15 min) at the end of the run."""
    return "%s, %d cores, Python %s; load average at the end %.2f %.2f %.2f" % (
        platform.machine(),
        os.cpu_count(),
        platform.python_version(),
        *os.getloadavg(),
    )


def finish(lines, out) -> str:
    """``lines`` and the machine line as Markdown: printed, and written to ``out`` in one go."""
    text = "\n".join(list(lines) + ["", machine_line()]) + "\n"
    print(text)
    Path(out).write_text(text)
    return text
