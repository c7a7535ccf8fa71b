"""Unit tests of pyomo_ucav.refine on synthetic error arrays (no solver, no Pyomo)."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyomo_ucav.mesh import Mesh
from pyomo_ucav.refine import (
    STRATEGIES,
    Decision,
    RefineConfig,
    apply_decisions,
    decide,
    refine,
    refine_curvature,
    refine_ph,
)

TOL = 1e-6
#: the paper's node ranges (section 5.2.2) and the GPOPS-II default
NODE_RANGES = [(2, 3), (3, 5), (5, 8), (8, 12), (3, 10)]


def curv(**kw):
    return RefineConfig(tol=TOL, strategy="curvature", **kw)


def ph(**kw):
    return RefineConfig(tol=TOL, strategy="ph", **kw)


def check_mesh(new, old, cfg, errors):
    """Breakpoints valid and nested; every refined interval inside the node range."""
    bp = np.asarray(new.breakpoints)
    assert bp[0] == 0.0 and bp[-1] == 1.0 and np.all(np.diff(bp) > 0)
    assert set(old.breakpoints) <= set(new.breakpoints)  # refinement only adds points
    lo, hi = cfg.degree_range
    for k, e in enumerate(errors):
        a, b = old.breakpoints[k], old.breakpoints[k + 1]
        inside = [j for j in range(new.intervals) if new.breakpoints[j] >= a and new.breakpoints[j + 1] <= b]
        degs = [new.degrees[j] for j in inside]
        if e > cfg.tol:
            assert all(lo <= d <= hi for d in degs), (k, degs)
            assert sum(degs) > old.degrees[k] or len(inside) > 1
        else:
            assert degs == [old.degrees[k]]


# -- Darby-Hager-Rao curvature rule ---------------------------------------------------------
def test_curvature_keeps_converged_intervals():
    mesh = Mesh.uniform(3, 5)
    new = refine(mesh, [1e-7, 1e-6, 0.0], curv(), curvature=[5.0, 5.0, 5.0])
    assert new == mesh


def test_curvature_raises_smooth_interval_by_L():
    # L = ceil(log10(3e-4 / 1e-6)) = 3 -> N = 4 + 3 = 7
    decisions = decide(Mesh.uniform(1, 4), [3e-4], curv(), curvature=[1.5])
    assert decisions == [Decision("raise", 7)]


def test_curvature_splits_curved_interval():
    # r = 2.5 >= 2: split into max(2, ceil(1.2 * L)) = ceil(3.6) = 4 pieces at N_min
    decisions = decide(Mesh.uniform(1, 4), [3e-4], curv(), curvature=[2.5])
    assert decisions == [Decision("split", 3, 4)]
    new = apply_decisions(Mesh.uniform(1, 4), decisions)
    np.testing.assert_allclose(new.breakpoints, [0, 0.25, 0.5, 0.75, 1])
    assert new.degrees == (3, 3, 3, 3)


def test_curvature_minimum_two_pieces():
    # e just above tol: L = 1 -> max(2, ceil(1.2)) = 2
    assert decide(Mesh.uniform(1, 4), [2e-6], curv(), curvature=[9.0]) == [Decision("split", 3, 2)]


def test_curvature_splits_when_degree_would_pass_upper_bound():
    # L = 5, N = 8: 13 > 10 -> split (the brief's rule) ...
    decisions = decide(Mesh.uniform(1, 8), [1e-1 * 0.9], curv(), curvature=[1.0])
    assert decisions[0].action == "split" and decisions[0].degree == 3
    # ... while GPOPS 4 caps the degree at N_max first
    decisions = decide(Mesh.uniform(1, 8), [1e-1 * 0.9], curv(overflow="cap"), curvature=[1.0])
    assert decisions == [Decision("raise", 10)]
    # at N_max already: split in both variants
    assert decide(Mesh.uniform(1, 10), [1e-4], curv(overflow="cap"), curvature=[1.0])[0].action == "split"


def test_curvature_raises_to_at_least_n_min():
    assert decide(Mesh.uniform(1, 2), [2e-6], curv(degree_range=(5, 8)), curvature=[1.0]) == [Decision("raise", 5)]


def test_curvature_needs_ratios():
    with pytest.raises(ValueError, match="curvature ratio"):
        decide(Mesh.uniform(2, 4), [1.0, 1.0], curv())


def test_refine_curvature_wrapper_matches_config():
    mesh = Mesh.uniform(3, 4)
    e, r = [1e-3, 1e-8, 1e-2], [1.0, 1.0, 3.0]
    assert refine_curvature(mesh, e, r, tol=TOL) == refine(mesh, e, curv(), curvature=r)


# -- Patterson-Hager-Rao ph rule ------------------------------------------------------------
def test_ph_raises_by_predicted_P():
    # P = ceil(log(1e-3/1e-6) / log(4)) = ceil(4.98) = 5 -> 9 <= 10
    assert decide(Mesh.uniform(1, 4), [1e-3], ph()) == [Decision("raise", 9)]


def test_ph_minimum_increase_is_one():
    # log(1.01) / log(6) < 1 -> P = 1
    assert decide(Mesh.uniform(1, 6), [1.01e-6], ph()) == [Decision("raise", 7)]


def test_ph_splits_into_ceil_of_N_plus_P_over_Nmin():
    # N = 8, e = 1e-2: P = ceil(log(1e4)/log(8)) = ceil(4.43) = 5; 13 > 10
    # -> max(ceil(13/3), 2) = 5 pieces with 3 points
    assert decide(Mesh.uniform(1, 8), [1e-2], ph()) == [Decision("split", 3, 5)]
    expected_p = math.ceil(math.log(1e-2 / TOL) / math.log(8))
    assert expected_p == 5


def test_ph_at_least_two_pieces():
    # N = 10 at N_max, P = 1: max(ceil(11/8), 2) = 2 pieces
    cfg = ph(degree_range=(8, 10))
    assert decide(Mesh.uniform(1, 10), [2e-6], cfg) == [Decision("split", 8, 2)]


def test_refine_ph_wrapper_matches_config():
    mesh = Mesh([0, 0.1, 0.5, 1], [4, 8, 3])
    e = [1e-3, 1e-2, 1e-9]
    assert refine_ph(mesh, e, tol=TOL) == refine(mesh, e, ph())


# -- both strategies ----------------------------------------------------------------------------
@pytest.mark.parametrize("node_range", NODE_RANGES)
@pytest.mark.parametrize("strategy", ["curvature", "ph"])
def test_degree_range_and_breakpoints_on_random_errors(node_range, strategy):
    rng = np.random.default_rng([*node_range, STRATEGIES.index(strategy)])
    cfg = RefineConfig(tol=TOL, degree_range=node_range, strategy=strategy)
    for _ in range(25):
        K = int(rng.integers(1, 12))
        cuts = np.sort(rng.uniform(0, 1, K - 1))
        mesh = Mesh(np.r_[0.0, cuts, 1.0], rng.integers(node_range[0], node_range[1] + 1, K))
        errors = 10.0 ** rng.uniform(-10, 2, K)
        ratio = rng.uniform(0.5, 5.0, K)
        new = refine(mesh, errors, cfg, curvature=ratio)
        check_mesh(new, mesh, cfg, errors)


def test_all_converged_is_a_fixed_point():
    mesh = Mesh([0, 0.3, 1], [4, 6])
    for cfg in (curv(), ph()):
        assert refine(mesh, [1e-9, 1e-7], cfg, curvature=[3.0, 3.0]) == mesh


def test_error_estimate_like_object_and_nan():
    class Est:
        interval_error = np.array([np.nan, 1e-9])
        curvature_ratio = np.array([1.0, 1.0])

    decisions = decide(Mesh.uniform(2, 4), Est(), curv())
    assert decisions[0].action in ("raise", "split")  # an unknown error is refined
    assert decisions[1] == Decision("keep", 4)


def test_wrong_length_raises():
    with pytest.raises(ValueError, match="2 intervals"):
        decide(Mesh.uniform(2, 4), [1.0, 1.0, 1.0], ph())


def test_min_width_guard():
    mesh = Mesh([0, 1e-9, 1], [3, 3])
    cfg = ph(min_width=1e-9)
    decisions = decide(mesh, [1.0, 1e-9], cfg)
    assert decisions[0] == Decision("raise", 10)  # cannot split, raise instead
    new = apply_decisions(mesh, decisions)
    assert min(new.widths) >= 1e-9 * (1 - 1e-12)


def test_reduce_lowers_only_very_accurate_intervals():
    mesh = Mesh.uniform(3, 10)
    cfg = ph(reduce=True)
    # e = 1e-12: floor(log(1e-6 / 1e-11) / log(10)) = 5 -> 10 - 5 = 5
    decisions = decide(mesh, [1e-12, 5e-7, 1e-3], cfg)
    assert decisions[0] == Decision("lower", 5)
    assert decisions[1] == Decision("keep", 10)  # not far enough below tol
    assert decisions[2].action == "split"


def test_config_validation():
    with pytest.raises(ValueError, match="degree_range"):
        RefineConfig(degree_range=(5, 3))
    with pytest.raises(ValueError, match="strategy"):
        RefineConfig(strategy="h")
    with pytest.raises(ValueError, match="tol"):
        RefineConfig(tol=0.0)


def test_refine_imports_no_pyomo():
    """refine, mesh and quadrature stay free of Pyomo (design.md §4 'forbidden' contract)."""
    pkg = Path(__file__).resolve().parents[1] / "pyomo_ucav"
    code = (
        "import sys, types; pkg = types.ModuleType('pyomo_ucav'); "
        "pkg.__path__ = [%r]; sys.modules['pyomo_ucav'] = pkg; "
        "import pyomo_ucav.refine; "
        "bad = [m for m in sys.modules if m == 'pyomo' or m.startswith('pyomo.')]; "
        "assert not bad, bad" % str(pkg)
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# -- path-aware splits -------------------------------------------------------------------------
class _PathErrors:
    """An error object as pyomo_ucav.error gives it: interval errors and path locations."""

    def __init__(self, interval_error, path_location, curvature_ratio=None):
        self.interval_error = np.asarray(interval_error, dtype=float)
        self.path_location = np.asarray(path_location, dtype=float)
        self.curvature_ratio = (
            np.ones(len(interval_error)) if curvature_ratio is None else np.asarray(curvature_ratio, dtype=float)
        )


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_path_violation_splits_at_its_location(strategy):
    mesh = Mesh([0.0, 0.5, 1.0], [6, 6])
    # interval 0: the dynamics drive its error; interval 1: a path violation at s = 0.62
    errors = _PathErrors([1e-3, 1e-3], [np.nan, 0.62])
    cfg = RefineConfig(tol=1e-4, degree_range=(6, 12), strategy=strategy)
    new = refine(mesh, errors, cfg)
    assert new.breakpoints[-3:] == (0.5, 0.62, 1.0)
    assert new.degrees[-2:] == (6, 6)  # both pieces get N_min = 6 points
    first = [d for b, d in zip(new.breakpoints, new.degrees) if b < 0.5]
    assert sum(first) > 6  # raised or split by the dynamics rule
    off = refine(mesh, errors, RefineConfig(tol=1e-4, degree_range=(6, 12), strategy=strategy, path_split=False))
    assert 0.62 not in off.breakpoints


def test_path_split_is_kept_off_the_interval_ends():
    mesh = Mesh.uniform(1, 5)
    cfg = RefineConfig(tol=1e-4, degree_range=(3, 10), path_edge=0.05)
    # e = 1e-3: L = 1, two pieces, the breakpoint clipped to 0.95 (or 0.05)
    assert refine(mesh, _PathErrors([1e-3], [0.999]), cfg).breakpoints == (0.0, 0.95, 1.0)
    assert refine(mesh, _PathErrors([1e-3], [0.0]), cfg).breakpoints == (0.0, 0.05, 1.0)


@pytest.mark.parametrize("e, pieces", [(2e-4, 2), (1e-3, 2), (1e-2, 3), (1e-1, 4), (1e3, 8)])
def test_path_split_makes_the_curvature_rules_piece_count(e, pieces):
    """P = max(2, ceil(1.2 L)) pieces at N_min (capped at path_max_pieces), one at s*."""
    mesh = Mesh([0.0, 0.2, 1.0], [3, 7])
    cfg = RefineConfig(tol=1e-4, degree_range=(3, 10))
    new = refine(mesh, _PathErrors([0.0, e], [np.nan, 0.4]), cfg)
    inner = [b for b in new.breakpoints if 0.2 <= b <= 1.0]
    assert len(inner) - 1 == pieces and 0.4 in inner
    assert new.degrees[1:] == (3,) * pieces
    # equal spacing on each side of s*
    left, right = [b for b in inner if b <= 0.4], [b for b in inner if b >= 0.4]
    for side in (left, right):
        if len(side) > 2:
            np.testing.assert_allclose(np.diff(side), np.diff(side)[0])


def test_converged_intervals_ignore_their_path_location():
    mesh = Mesh.uniform(2, 5)
    new = refine(mesh, _PathErrors([1e-5, 1e-5], [0.3, 0.7]), RefineConfig(tol=1e-4))
    assert new == mesh


def test_path_split_respects_min_width():
    mesh = Mesh([0.0, 1e-6, 1.0], [4, 4])
    cfg = RefineConfig(tol=1e-4, degree_range=(3, 8), min_width=1e-6)
    dec = decide(mesh, _PathErrors([1e-2, 0.0], [5e-7, np.nan]), cfg)
    assert dec[0].action == "raise" and dec[0].degree == 8  # cannot split below min_width


def test_path_settings_are_validated():
    with pytest.raises(ValueError, match="path_edge"):
        RefineConfig(path_edge=0.6)
    with pytest.raises(ValueError, match="path_max_pieces"):
        RefineConfig(path_max_pieces=1)
