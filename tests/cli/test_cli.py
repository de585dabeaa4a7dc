import json
import textwrap

import pytest
from click.testing import CliRunner

from msvi.cli import main


@pytest.fixture
def runner():
    return CliRunner()


def test_verify_builtin_model_prints_every_check(runner):
    result = runner.invoke(main, ["verify", "elastic-string"])
    assert result.exit_code == 0, result.output
    for equation in ["(3.8)", "(3.4)", "(3.5)", "(3.10)", "Prop. 3.5", "(3.13)", "(3.14)-(3.15)",
                     "Theorem 3.13", "(3.31)"]:
        assert equation in result.output
    assert "FAILS" not in result.output


def test_verify_json_for_a_user_model_on_the_command_line(runner, tmp_path, monkeypatch):
    (tmp_path / "my_models.py").write_text(textwrap.dedent("""
        import jax.numpy as jnp
        import msvi

        def phi4():
            def density(y0, y1, y2, dt, ds):
                vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
                return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 - 0.25 * (y0**2 - 1.0) ** 2)
            return msvi.DiscreteLagrangian(density, name="phi^4")

        def broken():
            return msvi.DiscreteLagrangian(lambda y0, y1, y2, dt, ds: jnp.log(y0 - 10.0))

        def not_a_model():
            return 42
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    result = runner.invoke(main, ["verify", "my_models:phi4", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["density"] == "phi^4"
    assert all(c["holds"] for c in report["checks"] if c["expect_zero"])
    assert {c["equation"] for c in report["checks"]} >= {"(3.8)", "(3.10)", "Prop. 3.5"}

    failing = runner.invoke(main, ["verify", "my_models:broken"])
    assert failing.exit_code == 2
    assert "failed to evaluate" in failing.output and "Traceback" not in failing.output
    wrong = runner.invoke(main, ["verify", "my_models:not_a_model"])
    assert wrong.exit_code == 2 and "must return a msvi.DiscreteLagrangian" in wrong.output


@pytest.mark.parametrize("model, message", [
    ("no_such_module:f", "cannot load model 'no_such_module:f'"),
    ("json:no_such_factory", "cannot load model 'json:no_such_factory'"),
    ("no-such-model", "unknown model 'no-such-model'"),
])
def test_verify_bad_model_path_exits_2_with_one_line(runner, model, message):
    result = runner.invoke(main, ["verify", model])
    assert result.exit_code == 2
    assert message in result.output
    assert "Traceback" not in result.output


def test_run_wave_scenario_writes_outputs(runner, tmp_path):
    result = runner.invoke(main, ["run", "wave", "--out", str(tmp_path / "w")])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["max_error_vs_exact"] <= 1e-12
    assert (tmp_path / "w" / "solution.nc").exists() and list((tmp_path / "w").glob("*.png"))
    assert not list((tmp_path / "w").glob(".*tmp"))


def test_run_seed_beam_literal_writes_what_it_computed_and_exits_1(runner, tmp_path):
    """The seed's literal end data stop the march at (j, a) = (34, 2) (docs/beam.md): the
    outputs up to the failure are written and the exit status is 1."""
    out = tmp_path / "seed"
    result = runner.invoke(main, ["run", "seed-beam-literal", "--out", str(out)])
    assert result.exit_code == 1
    assert "(34, 2)" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "seed-beam-literal" and summary["status"] == "failed"
    j, a = summary["failure"]["node"]
    assert (j, a) == (34, 2) and summary["failure"]["residual"] > 0.5
    assert summary["momentum_map_drift"] <= 1e-12 and summary["noether_residual"] <= 1e-10
    from msvi.io.results import read_netcdf

    ds = read_netcdf(out / "solution.nc")
    assert ds.sizes["node"] == a + 1
    assert (out / "paraview" / "beam.pvd").exists()
    figures = sorted(out.glob("*.png"))
    assert figures

    shown = runner.invoke(main, ["show", str(out)])
    assert shown.exit_code == 0 and "status" in shown.output and "failed" in shown.output
    for figure in figures:
        figure.unlink()
    redrawn = runner.invoke(main, ["plot", str(out)])
    assert redrawn.exit_code == 0, redrawn.output
    assert sorted(out.glob("*.png")) == figures
    empty = runner.invoke(main, ["show", str(tmp_path / "nothing")])
    assert empty.exit_code == 2 and "holds no msvi results" in empty.output
