"""Task allocation of the general control agent (paper section 2): optimal, and the paper's choice."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from models.ucav import load_scenario
from models.ucav.allocation import allocate, assign, cost_matrix, leg_cost_s

from .conftest import SCENARIOS


def brute_force(costs, capacity):
    """Minimum over every map target -> aircraft with at most ``capacity`` targets per aircraft."""
    n_rows, n_cols = costs.shape
    best = math.inf
    for rows in itertools.product(range(n_rows), repeat=n_cols):
        if max(np.bincount(rows, minlength=n_rows)) <= capacity:
            best = min(best, sum(costs[r, c] for c, r in enumerate(rows)))
    return best


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(1, 4), st.integers(1, 4), st.integers(1, 2), st.integers(0, 2**32 - 1))
def test_assignment_is_optimal(n_rows, n_cols, capacity, seed):
    costs = np.random.default_rng(seed).uniform(0.0, 100.0, (n_rows, n_cols))
    if n_cols > capacity * n_rows:
        with pytest.raises(ValueError, match="targets for"):
            assign(costs, capacity)
        return
    per_row, total = assign(costs, capacity)
    assert sorted(c for cols in per_row for c in cols) == list(range(n_cols))  # every target, once
    assert all(len(cols) <= capacity for cols in per_row)
    assert total == pytest.approx(sum(costs[r, c] for r, cols in enumerate(per_row) for c in cols))
    assert total == pytest.approx(brute_force(costs, capacity), rel=1e-12)


def brute_force_partial(costs):
    """Minimum over every injective map aircraft -> target (more targets than aircraft)."""
    n_rows, n_cols = costs.shape
    return min(sum(costs[r, c] for r, c in enumerate(cols)) for cols in itertools.permutations(range(n_cols), n_rows))


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.integers(1, 3), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_partial_assignment_takes_the_cheapest_targets(n_rows, extra, seed):
    """Online (more open targets than aircraft): every aircraft one target, the set of least cost."""
    costs = np.random.default_rng(seed).uniform(0.0, 100.0, (n_rows, n_rows + extra))
    per_row, total = assign(costs, partial=True)
    chosen = [c for cols in per_row for c in cols]
    assert all(len(cols) == 1 for cols in per_row) and len(set(chosen)) == n_rows
    assert total == pytest.approx(brute_force_partial(costs), rel=1e-12)


def test_fewer_targets_than_aircraft_and_several_per_aircraft():
    costs = np.array([[1.0, 5.0, 6.0], [9.0, 9.0, 9.0], [2.0, 1.0, 8.0]])
    assert assign(costs[:, :1], 1)[0] == [[0], [], []]  # one target: the others escort
    per_row, total = assign(costs, 2)  # aircraft 0 takes two targets, aircraft 1 none
    assert per_row == [[0, 2], [], [1]] and total == pytest.approx(8.0)
    with pytest.raises(ValueError, match="non-finite"):
        assign(np.array([[np.nan]]))


def test_leg_cost_without_threats_is_the_flight_time():
    assert leg_cost_s((0, 0, 1), (3, 4, 1), (3, 4, 1), 250.0, []) == pytest.approx(5000.0 / 250.0)


def test_offline_cases():
    case1 = load_scenario(SCENARIOS / "offline_case1.toml")
    a = allocate(case1)
    assert a.targets == {"leader": ("target-1",), "follower": ()}  # the paper's: the leader attacks
    # offline case 2: both pairings cost the same to 0.3 % on the straight-line estimate (a tie);
    # the scenario fixes the paper's (leader -> target-1, follower -> target-2)
    case2 = load_scenario(SCENARIOS / "offline_case2.toml")
    b = allocate(case2)
    paper = b.costs[0, b.target_names.index("target-1")] + b.costs[1, b.target_names.index("target-2")]
    assert b.cost_s <= paper <= 1.003 * b.cost_s
    # the threat term: the estimate exceeds the pure flight time, by more where legs pass near zones
    pure = cost_matrix(case2, b.target_names, threat_weight=0.0)
    assert np.all(b.costs >= pure) and (b.costs - pure).max() > 0.1


def test_scenario_with_automatic_allocation(tmp_path):
    from models.ucav import ScenarioError, build_model, scenario_from_dict
    from models.ucav.scenario import read_toml

    doc = read_toml(SCENARIOS / "offline_case1.toml")
    for v in doc["vehicles"]:
        v.pop("target", None)
        v.pop("release_time_s", None)
    doc["allocation"] = {"mode": "auto"}
    scn = scenario_from_dict(doc, "auto.toml")
    assert [(v.name, v.target) for v in scn.vehicles] == [("leader", "target-1"), ("follower", None)]
    m = build_model(scn)
    assert list(m.E) == [1] and m.ucav.events[0].vehicle == "leader"  # one release: two phases
    doc["vehicles"][1]["target"] = "target-1"
    with pytest.raises(ScenarioError, match=r'auto\.toml: vehicles\[1\]\.target: allocation\.mode = "auto"'):
        scenario_from_dict(doc, "auto.toml")
