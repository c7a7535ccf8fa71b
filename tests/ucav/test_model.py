"""Structure of the undiscretised multi-phase model, and what discretisation does to it."""

import math

import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar, Integral

from models.ucav import build_model, discretize, initialize, load_scenario
from models.ucav.transcribe import collocated_points
from models.ucav.variables import CONTROLS, STATES


@pytest.fixture(scope="module")
def case1(scenario_dir):
    return load_scenario(scenario_dir / "offline_case1.toml")


def test_coordinated_flight_has_no_sideslip_variables(case1):
    """Coordinated (default): beta and beta_dot are 0 in every row; "free" gives them an ODE and bounds."""
    from pyomo.core.expr import identify_variables

    m = build_model(case1)
    names = {
        v.parent_component().local_name
        for c in m.component_data_objects((pyo.Constraint, pyo.Objective), active=True)
        for v in identify_variables(c.expr)
    }
    assert {"x", "v", "mu", "alpha_dot", "mu_dot", "delta"} <= names
    assert not names & {"beta", "beta_dot", "dbeta"}
    assert "lateral_load_factor" not in m.ENVELOPE
    free = build_model(case1.model_copy(update={"airframe": case1.airframe.model_copy(update={"sideslip": "free"})}))
    assert list(free.STATE) == list(STATES) and "lateral_load_factor" in free.ENVELOPE
    assert isinstance(free.phase[1].dbeta, DerivativeVar)
    assert free.phase[1].beta_dot["leader", 0.0].ub == pytest.approx(math.radians(10.0))  # Table 2
    assert m.phase[1].beta_dot["leader", 0.0].ub == 0.0


def test_undiscretised_multiphase_structure(case1):
    m = build_model(case1)
    assert list(m.P) == [1, 2] and list(m.E) == [1]  # one release -> two phases
    for p in m.P:
        b = m.phase[p]
        assert isinstance(b.t, ContinuousSet) and list(b.t) == [0.0, 1.0]  # normalised time, not discretised
        assert b.T.lb > 0
        assert list(m.STATE) == [s for s in STATES if s != "beta"]  # coordinated flight: beta = 0
        for s in m.STATE:
            assert isinstance(getattr(b, "d" + s), DerivativeVar)
        for c in CONTROLS:
            assert getattr(b, c)["leader", 0.0].lb is not None
        assert isinstance(b.J_threat, Integral) and isinstance(b.J_collision, Integral)
    # boundary conditions of paper Table 3 are fixed variables
    assert m.phase[1].psi["leader", 0.0].fixed and m.phase[1].psi["leader", 0.0].value == pytest.approx(1.0471976)
    assert m.phase[2].x["follower", 1.0].fixed and m.phase[2].x["follower", 1.0].value == 29.0
    assert not m.phase[2].v["follower", 1.0].fixed  # terminal speed free
    # the mass jump of the release sits in the linkage constraint of the releasing vehicle only
    for name in ("leader", "follower"):
        m.phase[1].m[name, 1.0].set_value(15.0)
        m.phase[2].m[name, 0.0].set_value(14.7)  # [t]: 300 kg less after the boundary

    def residual(con):
        return pyo.value(con.body) - pyo.value(con.upper)

    assert residual(m.link[2, "m", "leader"]) == pytest.approx(0.0, abs=1e-12)
    assert abs(residual(m.link[2, "m", "follower"])) == pytest.approx(0.3)


@pytest.mark.parametrize("end_constraints", [True, False])
def test_window_form_free_end_fixed_length_relative_releases(case1, end_constraints):
    """`WindowForm`: no withdrawal point, no t_f window; releases min_phase_s inside the window's
    ends measured from t_start; zones and separation at the last node only with end_constraints;
    eq (9) only for the releases kept; the objective is the mission cost plus extra_cost."""
    from models.ucav.model import WindowForm

    m = build_model(case1, window=WindowForm(end_constraints=end_constraints, min_phase_s=2.0, commanded=(False,)))
    last = m.phase[2]
    assert not last.x["follower", 1.0].fixed and m.phase[1].x["follower", 0.0].fixed
    assert m.component("final_time") is None and m.component("release_window") is None
    assert m.phase[1].T.lb == 2.0 and m.window_length.fixed and list(m.E_TIMED) == []
    assert (("leader", "Threat-1", 1.0) in last.zone) == end_constraints
    assert (("leader/follower", 1.0) in last.separation) == end_constraints
    # a release 2 s after t_start: on the lower edge, 13 s before the end
    m.t_start.fix(40.0)
    m.window_length.fix(15.0)
    m.phase[1].T.set_value(2.0)
    m.phase[2].T.set_value(13.0)
    assert pyo.value(m.window_release[1].body) == pytest.approx(2.0) == m.window_release[1].lower
    assert pyo.value(m.window_release_end[1].body) == pytest.approx(-13.0)
    assert pyo.value(m.window_duration.body) == pytest.approx(0.0)
    m.extra_cost.set_value(0.25)
    assert pyo.value(m.objective) == pytest.approx(pyo.value(m.mission_cost) + 0.25)


def test_every_pair_is_constrained_for_n_members(scenario_dir):
    m = build_model(load_scenario(scenario_dir / "formation3.toml"))
    assert len(m.V) == 3 and len(m.PAIR) == 3
    assert list(m.P) == [1, 2, 3] and len(m.E_TIMED) == 2


def test_discretisation_keeps_integrals_on_every_point(case1):
    m = build_model(case1)
    discretize(m, case1, intervals=3, degree=3)
    b = m.phase[2]
    assert len(b.t) == 3 * 3 + 1
    # the Integral uses the collocation points, not just tau = 0 and 1 (all sets discretised at once)
    expr = str(b.J_threat.expr)
    assert sum(f"leader,{t}]" in expr for t in collocated_points(b)) >= 3 * 3 - 1
    initialize(m, case1)
    assert 0.0 < pyo.value(m.J_threat) < pyo.value(m.J_time) * len(m.V)


def test_initial_guess_respects_bounds_and_boundary_conditions(case1):
    m = build_model(case1)
    discretize(m, case1, intervals=4, degree=4)
    initialize(m, case1)
    for p in m.P:
        b = m.phase[p]
        for name in STATES + CONTROLS:
            for v in getattr(b, name).values():
                assert (v.lb is None or v.value >= v.lb - 1e-12) and (v.ub is None or v.value <= v.ub + 1e-12)
    # the phases tile [0, t_f] and the release happens near the commanded time scale
    assert pyo.value(m.t_final) == pytest.approx(sum(pyo.value(m.phase[p].T) for p in m.P))
    assert 20.0 <= pyo.value(m.t_release[1]) <= 150.0


def test_envelope_backoff_tightens_the_control_rows_but_not_the_first_node(case1):
    """build_model(envelope_backoff=b): pitch and roll rates and the load factor hold (1 - b) of
    their limits at every node but the first of phase 1 (its state is given); the
    state-only rows (q, Mach, C_L) keep theirs."""
    from models.ucav.envelope import CONTROL_TERMS

    plain, tight = build_model(case1), build_model(case1, envelope_backoff=0.1)
    n_max = case1.airframe.load_factor_max
    for p in plain.P:
        for key in plain.phase[p].envelope:
            name, _, t = key
            a, b = plain.phase[p].envelope[key], tight.phase[p].envelope[key]
            scale = 0.9 if name in CONTROL_TERMS and not (p == 1 and t == 0.0) else 1.0
            for bound in ("lower", "upper"):
                x, y = getattr(a, bound), getattr(b, bound)
                assert (x is None) == (y is None), key
                if x is not None:
                    assert pyo.value(y) == pytest.approx(scale * pyo.value(x)), (key, bound)
    last = max(plain.phase[1].t)
    assert pyo.value(tight.phase[1].envelope["load_factor", "leader", last].upper) == pytest.approx(0.9 * n_max)
    with pytest.raises(ValueError, match="envelope_backoff"):
        build_model(case1, envelope_backoff=0.6)
