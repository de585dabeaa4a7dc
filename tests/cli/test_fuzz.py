"""A property of ``msvi run`` over configurations (issue 20): whatever the configuration, the
command exits 0, 1 or 2, prints no traceback, no internal error and no NumPy overflow
warning, and an exit 0 leaves
finite outputs (strict JSON, finite arrays) whose march was predicted stable or forced.

The configurations are the small ``wave`` and ``free-beam`` scenarios with a few keys
replaced by drawn values (good, bad, extreme, of the wrong type, unknown keys). The default
run draws a small sample of the wave's; ``-m slow`` draws many more, the beam's included."""

from __future__ import annotations

import json
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from msvi.cli import main
from msvi.config import as_dict, builtin_config
from msvi.io.results import read_netcdf

NUMBERS = st.one_of(
    st.sampled_from([0.05, 0.025, 0.1, 0.0, -0.05, 1e-300, 1e308, 1.7e308, 1e-12, 3.0]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10, 10),
    st.sampled_from(["0.1", True, [0.1], {"x": 1}]),
)
COUNTS = st.one_of(st.sampled_from([2, 3, 20, 40, 1, 0, -1, 10**9, 10**8]),
                   st.sampled_from([2.5, "20", None]))
NAMES = st.one_of(st.sampled_from(["ok-name", "../escaped", "/abs/path", ".hidden", "", "a/b",
                                   "x" * 300, "name with spaces", "nul\0byte"]),
                  st.text(max_size=12))

# (table, key) -> values; None for a top-level key
WAVE_KEYS = {
    ("grid", "N"): COUNTS, ("grid", "A"): st.sampled_from([2, 5, 20, 1, 10**8]),
    ("grid", "dt"): NUMBERS, ("grid", "ds"): NUMBERS, ("grid", "t0"): NUMBERS,
    ("grid", "s0"): NUMBERS, ("field", "c"): NUMBERS,
    ("march", "direction"): st.sampled_from(["time", "space", "diagonal", 3]),
    ("march", "chunk"): st.sampled_from([1, 7, 0, -5, 1.5, 10**7]),
    ("march", "rtol"): st.sampled_from([1e-12, 0.0, 1e-3, 1.0, float("nan")]),
    ("march", "max_iter"): st.sampled_from([1, 25, 0, 10**6]),
    ("initial", "width"): NUMBERS, ("initial", "centre"): NUMBERS,
    ("sides", "left"): st.sampled_from(["exact", "natural", "clamped"]),
    ("sides", "initial"): st.sampled_from(["exact", "natural"]),
    (None, "name"): NAMES,
    (None, "quadrature"): st.sampled_from(["triangle", "trapezoidal", "midpoint", "simpson"]),
    (None, "colour"): st.just("red"),
    ("output", "paraview_stride"): st.sampled_from([0, 3, -1]),
}
BEAM_KEYS = {
    ("grid", "N"): st.sampled_from([2, 6, 12, 1, 10**9]),
    ("grid", "dt"): NUMBERS, ("grid", "ds"): NUMBERS,
    (None, "gravity"): st.sampled_from([[0, 0, -9.81], [0, 0, -1e308], [0, 0, float("inf")],
                                        ["0", 0, 0], [0, 0]]),
    ("initial", "strain"): st.sampled_from([[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 0, 0, -1.0],
                                            [2.0, 0, 1.0, 0, 0, 1.0], [1e3, 0, 0, 0, 0, 1.0],
                                            [0, 0, 0, 0.5, 0, 1.0]]),
    ("initial", "velocity"): st.sampled_from([[0.0] * 6, [0, 0, 0, 0, 0, 1e8],
                                              [0, 0, 3.0, 0.1, 0, 0], [1e5, 0, 0, 0, 0, 0],
                                              [0, 0, 0, 0, -2500.0, 0], [0, 0, 0, 1e8, 0, 0]]),
    ("section", "side"): st.sampled_from([0.01, 1e-300, 1e308, 0.0, "0.01"]),
    ("material", "nu"): st.sampled_from([0.3, 0.5, 0.7, -1.0, "0.3"]),
    ("march", "local_solve"): st.sampled_from(["generic", "closed-form", "fast"]),
    ("march", "max_halvings"): st.sampled_from([0, 3, -1, 11, 2.5]),
    (None, "quadrature"): st.sampled_from(["triangle", "trapezoidal", "midpoint"]),
}


def base(model: str) -> dict:
    if model == "wave":
        data = as_dict(builtin_config("wave"))
        data["grid"].update(N=20, A=20, dt=0.05, ds=0.05)
    else:
        data = as_dict(builtin_config("free-beam"))
        data["grid"].update(N=6, A=4, ds=0.2)
        data["march"]["chunk"] = 4
    return data


def configs(model: str):
    keys = WAVE_KEYS if model == "wave" else BEAM_KEYS

    @st.composite
    def draw(draw_):
        data = base(model)
        chosen = draw_(st.lists(st.sampled_from(sorted(keys, key=str)), min_size=1, max_size=3,
                                unique=True))
        for table, key in chosen:
            value = draw_(keys[(table, key)])
            target = data if table is None else data.setdefault(table, {})
            if value is None:
                target.pop(key, None)
            else:
                target[key] = value
        return data

    return draw()


def _toml(data: dict) -> str | None:
    try:
        return tomli_w.dumps(data)
    except (TypeError, ValueError):     # e.g. a NUL in a string: not TOML at all
        return None


def finite_outputs(folder: Path) -> None:
    summary = json.loads((folder / "summary.json").read_text(),
                         parse_constant=lambda c: pytest.fail(f"summary.json holds {c}"))
    assert summary["status"] == "ok"
    stability = summary["stability"]
    assert (not stability["checked"] or stability["verdict"] == "stable"
            or stability["forced"])
    ds = read_netcdf(folder / "solution.nc")
    for name, var in ds.data_vars.items():
        if np.issubdtype(var.dtype, np.floating):
            assert np.isfinite(var.values).all(), name
    for key in ("max_error_vs_exact", "energy_relative_variation", "momentum_map_drift"):
        if key in summary:
            assert math.isfinite(summary[key])
    if "eta" in ds:            # the beam: strains inside the admissible range (docs/safety.md)
        from msvi.safety import BEAM_RANGES

        eta = ds["eta"].values
        lo, hi = BEAM_RANGES["stretch"]
        assert ((eta[..., 5] > lo) & (eta[..., 5] <= hi)).all()
        assert (np.linalg.norm(eta[..., 3:5], axis=-1) <= BEAM_RANGES["shear"]).all()
        assert (summary["ds"] * np.linalg.norm(eta[..., :3], axis=-1)
                < BEAM_RANGES["turn_per_element"]).all()


def check(data: dict) -> None:
    text = _toml(data)
    if text is None:
        return
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "fuzz.toml"
        config.write_text(text)
        out = Path(tmp) / "out"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = CliRunner().invoke(main, ["run", str(config), "--out", str(out), "-q"])
        output = result.output
        numpy_warnings = [str(w.message) for w in caught if "encountered" in str(w.message)]
        assert not numpy_warnings, (numpy_warnings, text)     # no overflow warning reaches
                                                              # the user
        assert result.exit_code in (0, 1, 2), (result.exit_code, output, text)
        assert "Traceback" not in output and "internal error" not in output, (output, text)
        assert not isinstance(result.exception, Exception) or isinstance(result.exception,
                                                                          SystemExit), text
        if result.exit_code == 2:
            assert not (out / "solution.nc").exists()
        if result.exit_code == 0:
            finite_outputs(out)


COMMON = dict(deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@settings(max_examples=12, **COMMON)
@given(configs("wave"))
def test_msvi_run_on_drawn_wave_configs_exits_0_1_or_2_without_traceback(data):
    check(data)


@pytest.mark.slow
@settings(max_examples=300, **COMMON)
@given(configs("wave"))
def test_msvi_run_on_many_drawn_wave_configs(data):
    check(data)


@pytest.mark.slow
@settings(max_examples=60, **COMMON)
@given(configs("beam"))
def test_msvi_run_on_drawn_beam_configs(data):
    check(data)
