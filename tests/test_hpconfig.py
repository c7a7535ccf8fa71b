"""HPConfig: one typed set of hp settings, refused with its name when out of range,
carried whole from the command line to the driver (from a PlanSpec: tests/test_plan.py)."""

import pytest

import pyomo_ucav as pu
from pyomo_ucav import cli
from pyomo_ucav.hpconfig import HPConfig
from pyomo_ucav.io import read_json

from .conftest import requires_cyipopt
from .hp_problems import lq

TOY = "tests/data/toy_plan_model.py"


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"tol": 0.0}, "'tol' must be a finite number > 0"),
        ({"tol": "small"}, "'tol' must be a number"),
        ({"degree_range": (5, 3)}, "'degree_range' must have 1 <= N_min <= N_max"),
        ({"degree_range": 4}, "'degree_range' must be two integers"),
        ({"strategy": "h"}, "'strategy' must be one of curvature, ph"),
        ({"warm_start": "hot"}, "'warm_start' must be one of auto, cold, primal, full"),
        ({"max_iterations": 0}, "'max_iterations' must be an integer >= 1"),
        ({"path_points": -1}, "'path_points' must be an integer >= 0"),
        ({"scheme": "LGL"}, "'scheme' must be one of"),
        ({"options": [1, 2]}, "'options' must be a table"),
        ({"refine_options": {"split": 3}}, "unknown field(s) split"),
        ({"progress_ratio": 0.0}, "'progress_ratio' must be a finite number > 0"),
        ({"progress_ratio": 1.5}, "'progress_ratio' must be in (0, 1]"),
        ({"end_bounds": "yes"}, "'end_bounds' must be true or false"),
    ],
)
def test_out_of_range_settings_are_refused_by_name(settings, message):
    with pytest.raises(ValueError, match=None) as err:
        HPConfig(**settings)
    assert message in str(err.value)


def test_unknown_setting_names_the_settings():
    with pytest.raises(TypeError) as err:
        HPConfig().replace(tolerance=1e-3)
    assert "tolerance" in str(err.value) and "degree_range" in str(err.value)
    with pytest.raises(TypeError):
        pu.solve_hp(lq, tolerance=1e-3, verbose=False)


def test_assignments_are_toml_values_and_merge_option_tables():
    base = HPConfig(options={"tol": 1e-8, "max_iter": 100})
    cfg = base.with_assignments(
        ["tol=1e-5", "degree_range=[6, 12]", "strategy=ph", "options={max_iter = 50}", "path_tol = 2e-4"]
    )
    assert cfg.tol == 1e-5 and cfg.degree_range == (6, 12) and cfg.strategy == "ph"
    assert cfg.options == {"tol": 1e-8, "max_iter": 50} and cfg.path_tol == 2e-4
    assert base.options["max_iter"] == 100  # the original is not changed
    with pytest.raises(ValueError, match="NAME=VALUE"):
        base.with_assignments(["tol"])


@requires_cyipopt
def test_plan_command_line_set_overrides_and_records_them(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(cli.Path(__file__).resolve().parents[1])
    s = tmp_path / "s.toml"
    s.write_text('[model]\nmodule = "%s"\n[problem]\nT = 1.0\n' % TOY)
    out = tmp_path / "run"
    assert (
        cli.main(["plan", str(s), "--out", str(out), "--quiet", "--set", "max_iterations=1", "--set", "strategy=ph"])
        == 0
    )
    doc = read_json(out / "result.json")
    assert doc["hp_config"]["max_iterations"] == 1 and doc["hp_config"]["strategy"] == "ph"
    assert doc["hp_config_overrides"] == ["max_iterations=1", "strategy=ph"]
    assert len(doc["mesh_history"]) == 1
    assert cli.main(["plan", str(s), "--out", str(tmp_path / "bad"), "--set", "degree_range=[9, 2]"]) == 2
    assert "--set: hp setting 'degree_range'" in capsys.readouterr().err
    assert not (tmp_path / "bad" / "result.json").exists()


def test_select_is_a_name_or_a_ranking_function():
    from pyomo_ucav.hpconfig import HPConfig, SELECTIONS

    assert HPConfig().select == "error" and set(SELECTIONS) == {"error", "dynamics", "last"}

    def rank(row):
        return (row.max_dynamics > 1e-2, row.max_path)

    cfg = HPConfig(select=rank)
    assert cfg.select is rank and cfg.as_dict()["select"].endswith("rank")
    with pytest.raises(ValueError, match="'select' must be one of error, dynamics, last"):
        HPConfig(select="best")


def test_nlp_backends_are_the_solvers_and_the_scenarios():
    """The three places that name the NLP backends (hpconfig imports no Pyomo, so it keeps
    its own tuple) name the same ones: the solver's, and the hp runs' per-mesh choice."""
    import typing

    from models.ucav.online.schema import WindowSettings
    from models.ucav.scenario import Solver
    from pyomo_ucav.hpconfig import NLP_BACKENDS
    from pyomo_ucav.solver import BACKENDS

    assert NLP_BACKENDS == BACKENDS + ("asl-first",)
    for section in (Solver, WindowSettings):
        assert set(typing.get_args(section.model_fields["nlp"].annotation)) == set(NLP_BACKENDS)
    for nlp in BACKENDS:
        assert HPConfig(nlp=nlp).backend(0) == HPConfig(nlp=nlp).backend(3) == nlp
    assert (HPConfig(nlp="asl-first").backend(0), HPConfig(nlp="asl-first").backend(1)) == ("asl", "auto")
    with pytest.raises(ValueError, match="nlp"):
        HPConfig(nlp="ampl")
