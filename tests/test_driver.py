"""hp driver (solve_hp, HPResult), against published and analytic optima.

Problems: the hyper-sensitive problem (J* = 3.36206, algorithms.md §3.1), Bryson-Denham
with x <= 1/9 (J* = 4, §3.4), and a smooth LQ problem x' = a x + u whose J* = ½ λ(0)
follows from the Hamiltonian system (tests/hp_problems.py, §2.1). The warm starts across
meshes are in tests/test_warmstart.py, the error estimate in tests/test_error.py.
"""

import numpy as np
import pyomo.environ as pyo
import pytest

import pyomo_ucav as pu
from pyomo_ucav.driver import HPResult, solve_hp

from .conftest import requires_cyipopt
from .hp_problems import benchmark, bryson_denham_indexed, lq, lq_optimum, two_sets

pytestmark = requires_cyipopt

HS = benchmark("hypersensitive")
BD = benchmark("bryson_denham")


# -- the driver on the three problems ----------------------------------------------------------
@pytest.fixture(scope="module", params=["curvature", "ph"])
def hypersensitive_hp(request):
    return solve_hp(HS.build, tol=1e-6, strategy=request.param, initialize=HS.initialize, verbose=False)


def test_hypersensitive_converges_to_published_optimum(hypersensitive_hp):
    hp = hypersensitive_hp
    assert hp.converged, hp.table()
    assert hp.history[-1].max_error <= 1e-6
    # J* = 3.36206 (GPOPS-II, pycollo's rtol 1e-5); asymptotic 3.3620569
    assert hp.objective == pytest.approx(HS.objective, rel=1e-5)
    assert hp.objective == pytest.approx(3.3620569, rel=2e-6)


def test_hypersensitive_mesh_concentrates_at_both_ends(hypersensitive_hp):
    mesh = hypersensitive_hp.mesh
    mid = (np.asarray(mesh.breakpoints[:-1]) + mesh.breakpoints[1:]) / 2
    density = np.asarray(mesh.degrees) / mesh.widths
    left, right = density[mid < 1e-3], density[mid > 1 - 1e-3]
    middle = density[np.abs(mid - 0.5) < 0.2]
    assert left.size and right.size and middle.size
    # boundary layers of width ~1e-3 of the span at each end: far denser than the middle
    assert left.max() > 1e3 * middle.max() and right.max() > 1e3 * middle.max()
    assert mesh.widths[0] < 1e-4 and mesh.widths[-1] < 1e-4


def test_hypersensitive_objective_converges(hypersensitive_hp):
    err = [abs(h.objective - HS.objective) for h in hypersensitive_hp.history]
    assert err[-1] < 1e-4 < err[0]
    assert err[-1] < 1e-3 * err[0]


@pytest.mark.parametrize("strategy", ["curvature", "ph"])
def test_bryson_denham_subdivides_near_corners(strategy):
    hp = solve_hp(BD.build, tol=1e-6, strategy=strategy, initialize=BD.initialize, verbose=False)
    assert hp.converged, hp.table()
    assert hp.objective == pytest.approx(BD.objective, rel=1e-5)  # J* = 4/(9 l) = 4
    mesh = hp.mesh
    widths = mesh.widths
    # the corners of u at t = 1/3 and 2/3 lie in the narrowest intervals ...
    for corner in (1.0 / 3.0, 2.0 / 3.0):
        k = int(mesh.interval_of(corner))
        assert widths[k] <= 1.0 / 16.0, (corner, mesh)
    # ... while the smooth arcs near t = 0, 1/2 and 1 keep wide ones
    for smooth in (0.05, 0.95):
        assert widths[int(mesh.interval_of(smooth))] >= 0.25 - 1e-12, mesh
    assert mesh.intervals > 4  # it did subdivide
    # the first mesh violates x <= 1/9 between the nodes; the last does not
    assert hp.history[0].max_path > 1e-6 >= hp.history[-1].max_path


@pytest.mark.parametrize("strategy", ["curvature", "ph"])
def test_smooth_problem_raises_degree(strategy):
    J = lq_optimum()
    hp = solve_hp(lq, mesh=pu.Mesh.uniform(2, 4), tol=1e-8, strategy=strategy, verbose=False)
    assert hp.converged, hp.table()
    assert hp.mesh.intervals == 2  # no split: p-refinement only
    assert max(hp.mesh.degrees) > 4
    assert hp.objective == pytest.approx(J, rel=1e-10)
    err = [abs(h.objective - J) for h in hp.history]
    assert all(b < a for a, b in zip(err, err[1:])), err


def test_smooth_problem_curvature_from_three_points():
    hp = solve_hp(lq, mesh=pu.Mesh.uniform(2, 3), tol=1e-9, strategy="curvature", verbose=False)
    assert hp.converged and hp.mesh.intervals == 2
    assert hp.objective == pytest.approx(lq_optimum(), rel=1e-12)


@pytest.mark.parametrize("node_range", [(2, 3), (3, 5), (5, 8), (8, 12)])
def test_paper_node_ranges(node_range):
    """The paper's node ranges (section 5.2.2) on Bryson-Denham."""
    lo, hi = node_range
    hp = solve_hp(
        BD.build,
        mesh=pu.Mesh.uniform(4, lo),
        tol=1e-5,
        degree_range=node_range,
        initialize=BD.initialize,
        verbose=False,
        max_iterations=12,
    )
    assert hp.converged, hp.table()
    for h in hp.history:
        assert all(lo <= n <= hi for _, degrees in h.meshes.values() for n in degrees)
    assert hp.objective == pytest.approx(BD.objective, rel=1e-4)


def test_two_sets_refined_independently():
    meshes = {"t1": pu.Mesh.uniform(2, 3), "t2": pu.Mesh.uniform(1, 3)}
    hp = solve_hp(two_sets, mesh=meshes, tol=1e-8, verbose=False)
    assert hp.converged
    assert set(hp.meshes) == {"t1", "t2"} and set(hp.errors) == {"t1", "t2"}
    assert hp.objective == pytest.approx(lq_optimum(a=1.0) + lq_optimum(a=-1.0), rel=1e-10)
    with pytest.raises(ValueError, match="set name"):
        solve_hp(two_sets, mesh=pu.Mesh.uniform(2, 3), verbose=False)


def test_indexed_states_and_var_bounds():
    """s[i, t] keys and a state Var bound as the path constraint give Bryson-Denham's J*."""
    hp = solve_hp(bryson_denham_indexed, tol=1e-6, verbose=False)
    assert hp.converged
    assert hp.objective == pytest.approx(4.0, rel=1e-5)
    assert hp.history[0].max_path > 1e-6  # the bound x <= 1/9 is checked between nodes
    assert set(hp.errors["t"].per_state) == {"s[1]", "s[2]"}


def test_model_instead_of_builder_is_cloned():
    model = lq()
    hp = solve_hp(model, mesh=pu.Mesh.uniform(2, 4), tol=1e-8, verbose=False)
    assert hp.converged and hp.objective == pytest.approx(lq_optimum(), rel=1e-10)
    assert model.t.get_discretization_info() == {}  # the given model stays undiscretised


# -- stopping reasons, history, report -----------------------------------------------------------
def test_max_iterations_and_history():
    hp = solve_hp(HS.build, tol=1e-6, max_iterations=2, initialize=HS.initialize, verbose=False)
    assert hp.reason == "max_iterations" and len(hp.history) == 2
    h = hp.history[1]
    assert h.iteration == 1 and h.n_collocation == sum(hp.mesh.degrees)
    assert h.n_variables > hp.history[0].n_variables and h.ipopt_iterations > 0
    assert h.build_time > 0 and h.solve_time > 0 and h.error_time > 0
    assert hp.result is not None and hp.model is not None
    assert hp.result.objective == pytest.approx(h.objective)


def test_solve_failure_keeps_last_good_solution():
    state = {"fail": False}

    def build():
        m = lq()
        if state["fail"]:  # an infeasible model from the second mesh on
            m.z = pyo.Var()
            m.z_lo = pyo.Constraint(expr=m.z >= 1)
            m.z_hi = pyo.Constraint(expr=m.z <= 0)
        return m

    def callback(row):
        state["fail"] = True

    hp = solve_hp(build, mesh=pu.Mesh.uniform(2, 3), tol=1e-12, verbose=False, callback=callback)
    assert hp.reason == "solve_failed"
    assert len(hp.history) == 2 and hp.history[1].status != "optimal"
    assert hp.result.ok and hp.meshes["t"] == pu.Mesh.uniform(2, 3)  # the first, good one
    assert hp.model.component("z") is None


def test_unconverged_run_returns_its_most_accurate_mesh(monkeypatch):
    """Without convergence the mesh with the smallest estimate is returned, not the last
    (online case 2's first window: 1.1e-3 at the 4th mesh, 1.3e-2 at the 5th)."""
    import pyomo_ucav.driver as driver

    real = driver._estimate
    factors = iter([1.0, 1e-3, 1.0])  # the second mesh made to look the most accurate

    def estimate(*args, **kwargs):
        errors, templates = real(*args, **kwargs)
        f = next(factors)
        for e in errors.values():
            e.integrated, e.defect, e.path = e.integrated * f, e.defect * f, e.path * f
        return errors, templates

    monkeypatch.setattr(driver, "_estimate", estimate)
    hp = solve_hp(HS.build, tol=1e-12, max_iterations=3, initialize=HS.initialize, verbose=False)
    assert hp.reason == "max_iterations" and len(hp.history) == 3
    assert hp.history[1].max_error < min(hp.history[0].max_error, hp.history[2].max_error)
    assert hp.selected == 1
    assert hp.objective == pytest.approx(hp.history[1].objective, rel=1e-12)
    assert hp.objective != hp.history[2].objective
    assert tuple(hp.mesh.degrees) == tuple(hp.history[1].meshes["t"][1])
    assert sum(hp.mesh.degrees) == hp.history[1].n_collocation
    assert max(e.max_error for e in hp.errors.values()) == hp.history[1].max_error
    assert "points=%d" % hp.history[1].n_collocation in str(hp)


@pytest.mark.parametrize("select", ["dynamics", "last"])
def test_what_an_unconverged_run_returns_is_a_setting(monkeypatch, select):
    import pyomo_ucav.driver as driver

    real = driver._estimate
    factors = iter([(1.0, 0.0), (1e-3, 1e3), (1.0, 0.0)])  # mesh 1: best dynamics, worst overall

    def estimate(*args, **kwargs):
        errors, templates = real(*args, **kwargs)
        fd, fp = next(factors)
        for e in errors.values():
            e.integrated, e.defect = e.integrated * fd, e.defect * fd
            e.path = e.path * fp + (fp > 1) * 1.0
        return errors, templates

    monkeypatch.setattr(driver, "_estimate", estimate)
    hp = solve_hp(HS.build, tol=1e-12, max_iterations=3, initialize=HS.initialize, verbose=False, select=select)
    assert hp.selected == {"dynamics": 1, "last": 2}[select]
    assert hp.objective == pytest.approx(hp.history[hp.selected].objective, rel=1e-12)
    with pytest.raises(ValueError, match="'select' must be one of error, dynamics, last"):
        solve_hp(HS.build, select="best", verbose=False)


def test_converged_run_returns_its_last_mesh():
    hp = solve_hp(HS.build, tol=1e-5, initialize=HS.initialize, verbose=False)
    assert hp.converged and hp.selected == len(hp.history) - 1


def test_warm_options_apply_to_warm_meshes_only():
    """max_iter = 0 for warm meshes: the cold first mesh solves, the second stops at once."""
    hp = solve_hp(
        HS.build, tol=1e-9, max_iterations=3, initialize=HS.initialize, verbose=False, warm_options={"max_iter": 0}
    )
    assert hp.history[0].status == "optimal" and hp.history[0].ipopt_iterations > 0
    assert hp.reason == "solve_failed" and hp.history[1].ipopt_iterations == 0
    cold = solve_hp(
        HS.build,
        tol=1e-9,
        max_iterations=2,
        initialize=HS.initialize,
        verbose=False,
        warm_start="cold",
        warm_options={"max_iter": 0},
    )
    assert all(h.status == "optimal" for h in cold.history)  # no warm mesh: the options never apply


def _hs_until(deadline, sleep):
    """The hyper-sensitive problem refined under ``deadline``, the callback sleeping
    ``sleep(now)`` seconds after each mesh."""
    import time

    return solve_hp(
        HS.build,
        tol=1e-12,
        max_iterations=4,
        initialize=HS.initialize,
        verbose=False,
        deadline=deadline,
        callback=lambda row: time.sleep(sleep(time.perf_counter())),
    )


def test_no_mesh_starts_after_the_deadline():
    import time

    deadline = time.perf_counter() + 3.0  # the first mesh takes well under a second
    hp = _hs_until(deadline, lambda now: max(deadline - now, 0) + 0.01)
    assert hp.reason == "deadline" and len(hp.history) == 1 and hp.history[0].status == "optimal"


def test_no_mesh_starts_that_the_last_mesh_says_cannot_end_by_the_deadline():
    """The first mesh (with its callback) takes over 1.6 s and ends before the 3 s deadline:
    a second mesh, at least as long, would run into it, so none starts."""
    import time

    hp = _hs_until(time.perf_counter() + 3.0, lambda now: 1.6)
    assert hp.reason == "deadline" and len(hp.history) == 1 and hp.history[0].status == "optimal"
    # without the deadline the same run goes on refining
    free = solve_hp(HS.build, tol=1e-12, max_iterations=2, initialize=HS.initialize, verbose=False)
    assert len(free.history) == 2


def test_asl_first_solves_the_first_mesh_from_an_nl_file_and_the_refined_from_templates(monkeypatch):
    """``nlp='asl-first'``: mesh 0 through ASL, the refined meshes from templates; the same
    meshes, iterations and objectives as either backend alone (the same NLP)."""
    import pyomo_ucav.driver as driver

    seen = []
    solve = driver._solve

    def spy(model, solver, options, scaling, warm, kept=None, backend="auto", templates=None):
        seen.append(backend)
        return solve(model, solver, options, scaling, warm, kept, backend, templates)

    monkeypatch.setattr(driver, "_solve", spy)
    runs = {
        nlp: solve_hp(HS.build, tol=1e-9, max_iterations=3, initialize=HS.initialize, verbose=False, nlp=nlp)
        for nlp in ("asl-first", "asl")
    }
    assert seen[:3] == ["asl", "auto", "auto"] and seen[3:] == ["asl"] * 3
    mixed, asl = runs["asl-first"], runs["asl"]
    assert [h.ipopt_iterations for h in mixed.history] == [h.ipopt_iterations for h in asl.history]
    for a, b in zip(mixed.history, asl.history):
        assert list(a.meshes["t"][1]) == list(b.meshes["t"][1])
        np.testing.assert_allclose(a.meshes["t"][0], b.meshes["t"][0], rtol=0, atol=1e-12)
        assert a.objective == pytest.approx(b.objective, rel=1e-9)


def test_callback_stops():
    hp = solve_hp(lq, mesh=pu.Mesh.uniform(2, 3), tol=1e-12, verbose=False, callback=lambda row: True)
    assert hp.reason == "callback" and len(hp.history) == 1


def test_progress_ratio_stops_where_refinement_did_not_cut_the_error_enough():
    """Without the rule, Bryson-Denham's errors fall mesh by mesh; a ratio just below a
    mesh's drop ends the run there ('no_progress', the best mesh returned), a ratio just
    above every drop changes nothing (the last mesh converges: it is not judged)."""
    free = solve_hp(BD.build, tol=1e-8, initialize=BD.initialize, verbose=False, max_iterations=4)
    errors = [h.max_error for h in free.history]
    drops = [b / a for a, b in zip(errors, errors[1:])]
    assert len(drops) >= 2 and all(d < 1.0 for d in drops), errors
    # the smallest drop (largest ratio) of a mesh that did not end the run by itself
    k = int(np.argmax(drops[:-1]))
    cut = solve_hp(
        BD.build, tol=1e-8, initialize=BD.initialize, verbose=False, max_iterations=4, progress_ratio=drops[k] * 0.99
    )
    assert cut.reason == "no_progress" and len(cut.history) == k + 2
    assert [h.max_error for h in cut.history] == pytest.approx(errors[: k + 2], rel=1e-6)
    assert cut.selected == int(np.argmin(errors[: k + 2]))
    loose = solve_hp(
        BD.build,
        tol=1e-8,
        initialize=BD.initialize,
        verbose=False,
        max_iterations=4,
        progress_ratio=min(1.0, max(drops[:-1]) * 1.01),
    )
    assert loose.reason == free.reason and len(loose.history) == len(free.history)


def test_accept_returns_the_mesh_it_took():
    """A check that takes mesh 1 (not the best by error) ends the run there and returns it."""
    seen = []

    def accept(model, row):
        seen.append((row.iteration, pyo.value(model.obj)))
        return row.iteration == 1

    hp = solve_hp(
        HS.build,
        mesh=pu.Mesh.uniform(4, 4),
        tol=1e-12,
        max_iterations=6,
        initialize=HS.initialize,
        verbose=False,
        accept=accept,
    )
    assert hp.reason == "accepted" and len(hp.history) == 2 and hp.selected == 1
    assert [it for it, _ in seen] == [0, 1]
    assert hp.objective == pytest.approx(hp.history[1].objective, rel=1e-12) == seen[1][1]
    assert seen[0][1] != pytest.approx(seen[1][1], rel=1e-9)  # the meshes differ: a real choice
    assert {n: (m.breakpoints, m.degrees) for n, m in hp.meshes.items()} == hp.history[1].meshes


def test_verbose_table_and_plot(tmp_path, capsys):
    hp = solve_hp(BD.build, tol=1e-4, initialize=BD.initialize, verbose=True)
    out = capsys.readouterr().out
    assert "max error" in out and "converged after" in out
    assert len(hp.table().splitlines()) == len(hp.history) + 2
    path = hp.plot(tmp_path / "mesh.png")
    assert path.exists() and path.stat().st_size > 10_000
    assert isinstance(hp, HPResult) and "converged" in str(hp)


def test_rejects_bad_arguments():
    with pytest.raises(ValueError, match="warm_start"):
        solve_hp(lq, warm_start="hot", verbose=False)
    with pytest.raises(ValueError, match="strategy"):
        solve_hp(lq, strategy="h", verbose=False)
    with pytest.raises(TypeError, match="callable"):
        solve_hp(42, verbose=False)


def test_a_mesh_row_is_written_with_none_where_nothing_was_obtained(tmp_path):
    """A failed mesh has no objective and no error estimate (NaN in memory, an interval's
    unknown error inf): its result-file row says None, and the result file takes it."""
    import math

    from pyomo_ucav.driver import MeshIteration
    from pyomo_ucav.io import read_json, write_json

    row = MeshIteration(
        iteration=1,
        meshes={"t": ((0.0, 0.5, 1.0), (4, 4))},
        n_collocation=8,
        n_variables=None,
        n_constraints=None,
        status="restoration_failed",
        objective=math.nan,
        errors={"t": np.array([1e-3, np.inf])},
    )
    rec = row.as_record()
    assert rec["objective"] is None and rec["max_error"] is None and rec["errors"] == {"t": [1e-3, None]}
    assert rec["status"] == "restoration_failed" and rec["iteration"] == 1
    back = read_json(write_json(tmp_path / "r.json", {"mesh_history": [row]}))
    assert back["mesh_history"][0]["objective"] is None and back["mesh_history"][0]["errors"]["t"] == [1e-3, None]


def test_end_bounds_reach_every_mesh_of_an_hp_run():
    """``HPConfig.end_bounds``: the meshes the driver transcribes carry the end-bound rows
    (the first and the refined ones); the first mesh's reported end control is within its
    bounds, where the plain run's is not."""
    from .test_transformation import _tracking_problem

    ends = {}
    for eb in (False, True):
        hp = solve_hp(_tracking_problem, mesh=pu.Mesh.uniform(2, 4), max_iterations=1, end_bounds=eb, verbose=False)
        assert hp.result.ok
        assert (hp.model.component("u_end_bound") is not None) is eb
        ends[eb] = hp.model.u[1.0].value
    assert ends[False] < -0.05 and ends[True] >= -1e-7
    hp = solve_hp(
        _tracking_problem, mesh=pu.Mesh.uniform(2, 4), tol=1e-4, max_iterations=3, end_bounds=True, verbose=False
    )
    assert hp.result.ok and len(hp.history) > 1 and hp.model.component("u_end_bound") is not None
    assert hp.model.u[1.0].value >= -1e-7
