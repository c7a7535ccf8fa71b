"""The data files the race's peers read are current with the sources they come from."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _f4_fits():
    spec = importlib.util.spec_from_file_location("f4_fits", ROOT / "bench" / "peers" / "f4_fits.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_f4_fits_json_is_current():
    """pycollo's and mpopt's F-4 fits come from ``bench/peers/f4_fits.json``, which records
    the SHA-1 of ``models/benchmarks/min_time_climb.py`` and the tables: an edit there (a
    docstring too) makes their race rows fail until ``python bench/peers/f4_fits.py --write``
    is run. Caught here, not in the race."""
    fits = _f4_fits()
    doc = fits.load()  # raises RuntimeError naming the command when stale
    assert doc and set(doc["sources_sha1"]) == set(fits.SOURCES)
