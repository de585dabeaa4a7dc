"""Predictions against observations of single marches, and the CLI."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from msvi.stability.cli import stability
from msvi.stability.observe import observe
from msvi.stability.predict import predict
from msvi.stability.problems import Problem, builtin


def test_unstable_wave_growth_matches_the_eigenvalue():
    """c dt/ds = 1.05, natural sides: the march grows like ρ^k, ρ the spectral radius of the
    finite matrix, ρ = exp(arccosh(|2 - 4 r² sin²(θ_max/2)|/2)) with θ_max = π(A-1)/A; the
    observed root-mean-square growth matches the predicted one to 0.15 decades."""
    A, r = 16, 1.05
    p = Problem("wave", "time", dt=r * 0.05, ds=0.05, N=60, A=A)
    pred, obs = predict(p), observe(p)
    b = 2 - 4 * r**2 * np.sin(np.pi * (A - 1) / (2 * A)) ** 2
    assert pred.radius == pytest.approx(np.exp(np.arccosh(abs(b) / 2)), rel=1e-9)
    assert pred.verdict == obs.verdict == "unstable"
    assert abs(pred.log10_amplification - obs.log10_amplification) < 0.15
    assert pred.log10_amplification <= pred.log10_worst + 1e-12


def test_space_stepping_of_sine_gordon_is_evanescent():
    """About φ = 0 the space march of φ_tt - φ_ss + sin φ = 0 has, at ω = 0, the roots of
    z + 1/z = 2 + Δs² (a real growth e^{Δs} per step): per-step unstable for every step."""
    p = Problem("sine-gordon", "space", dt=0.1, ds=0.05, N=20, A=40)
    pred = predict(p)
    assert not pred.per_step_stable
    b = 2 + p.ds**2
    assert pred.symbol_radius == pytest.approx((b + math.sqrt(b * b - 4)) / 2, rel=1e-9)
    assert pred.symbol_theta == 0.0


def test_bad_inputs_name_the_value():
    with pytest.raises(ValueError, match="dt"):
        Problem("wave", "time", dt=-1.0, ds=0.1, N=4, A=4)
    with pytest.raises(ValueError, match="direction"):
        Problem("wave", "diagonal", dt=1.0, ds=0.1, N=4, A=4)
    with pytest.raises(ValueError, match="does not solve"):
        predict(Problem("sine-gordon", "time", dt=0.1, ds=0.1, N=4, A=4, state=1.0))
    with pytest.raises(KeyError, match="unknown scenario"):
        builtin("nope")


def test_cli_predict_json_and_text():
    runner = CliRunner()
    out = runner.invoke(stability, ["predict", "--model", "wave", "--dt", "0.0501", "--ds", "0.05",
                                    "--N", "60", "--A", "16", "--json"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.output)
    assert d["per_step_stable"] is False and d["courant"]["c"] == pytest.approx(1.002)
    out = runner.invoke(stability, ["predict", "seed-fig8-L6"])
    assert out.exit_code == 0, out.output
    assert "space stepping" in out.output and "verdict" in out.output
    out = runner.invoke(stability, ["predict", "--model", "wave"])
    assert out.exit_code != 0 and "--dt" in out.output
