"""Configurations: the schema, the TOML round trip of the built-in scenarios, and the command's
refusal of bad configs (exit status 2, the key named, nothing computed)."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from click.testing import CliRunner

from msvi.cli import main
from msvi.config import (ConfigError, as_dict, build, builtin_config, builtin_configs,
                         load_config, parse_config)
from msvi.models.beam.scenarios import SCENARIOS, SPECS

REQUIRED = {"seed-beam", "seed-beam-long", "seed-fig8-L3", "seed-fig8-L6", "cantilever",
            "free-beam", "sine-gordon-kink", "wave"}


@pytest.fixture
def runner():
    return CliRunner()


def small_free_beam(**grid) -> dict:
    data = as_dict(builtin_config("free-beam"))
    data["grid"].update({"N": 40, "A": 6, "ds": 0.1, **grid})
    data["name"] = "small"
    return data


def test_every_builtin_scenario_round_trips_through_scenario_show(runner):
    names = set(builtin_configs())
    assert REQUIRED <= names
    listed = runner.invoke(main, ["scenarios"])
    assert listed.exit_code == 0
    assert {line.split()[0] for line in listed.output.splitlines()} == names
    for name in names:
        shown = runner.invoke(main, ["scenario", "show", name])
        assert shown.exit_code == 0, shown.output
        assert parse_config(tomllib.loads(shown.output)) == builtin_config(name)


def test_a_builtin_config_builds_the_registered_scenario():
    for name, spec in SPECS.items():
        built = build(builtin_config(name))
        registered = SCENARIOS[name]
        assert built.grid == registered.grid and built.direction == registered.direction
        assert built.beam.material == registered.beam.material
        assert built.beam.section == registered.beam.section
        if registered.driven is not None:   # data measured on a driven truth: the same motion
            assert built.driven.motion == registered.driven.motion
            assert (built.driven.refine, built.driven.dt, built.driven.noise) == (
                registered.driven.refine, registered.driven.dt, registered.driven.noise)
            continue
        small = registered.grid if registered.grid.N <= 60 else None
        if small is not None:
            for x, y in zip(built.data(small), registered.data(small), strict=True):
                np.testing.assert_array_equal(x, y)


def test_edited_config_file_runs(runner, tmp_path):
    path = tmp_path / "mine.toml"
    shown = runner.invoke(main, ["scenario", "show", "free-beam"]).output
    path.write_text(shown.replace("N = 2000", "N = 30").replace("A = 40", "A = 5")
                    .replace("ds = 0.02", "ds = 0.16"))
    config = load_config(path)
    assert config.grid.N == 30 and config.name == "free-beam"
    out = tmp_path / "out"
    result = runner.invoke(main, ["run", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["steps_computed"] == 29
    assert summary["momentum_map_drift"] <= 1e-12
    from msvi.io.results import dataset_config, read_netcdf

    ds = read_netcdf(out / "solution.nc")
    assert dataset_config(ds) == as_dict(config)
    assert parse_config(tomllib.loads(ds.attrs["config_toml"])) == config
    assert ds.attrs["msvi_version"] == summary["msvi_version"]

    import xarray as xr

    with xr.open_dataset(out / "solution.nc") as plain:    # no msvi code in between
        expected = {"position": ("time", "node", "component"),
                    "rotation": ("time", "node", "component", "frame"),
                    "xi": ("cell_time", "node", "twist"), "eta": ("time", "segment", "twist"),
                    "mu": ("cell_time", "segment", "twist"),
                    "lam": ("cell_time", "segment", "twist"), "E_L": ("cell_time",),
                    "E_N": ("segment",), "J_L": ("cell_time", "twist"),
                    "J_N": ("segment", "twist")}
        for name, dims in expected.items():
            assert plain[name].dims == dims, name
        for name, variable in plain.data_vars.items():
            assert variable.attrs.get("units"), name
        for name in ("time", "cell_time", "arclength", "segment_arclength"):
            assert plain[name].attrs.get("units") in ("s", "m"), name
        np.testing.assert_array_equal(plain["position"].values, ds["position"].values)
        assert plain.sizes["time"] == 31 and plain.sizes["node"] == 6


@pytest.mark.parametrize("edit, key, reason", [
    (lambda d: d["grid"].update(colour=3), "grid.colour", "unknown key"),
    (lambda d: d.update(solver="fast"), "solver", "unknown key"),
    (lambda d: d["grid"].update(dt=-1e-4), "grid.dt", "greater than 0"),
    (lambda d: d["grid"].update(N="40"), "grid.N", "valid integer"),
    (lambda d: d["material"].update(nu=0.7), "material.nu", "less than or equal to 0.5"),
    (lambda d: d["section"].update(shape="hexagon"), "section.shape", "must be one of"),
    (lambda d: d["march"].update(direction="diagonal"), "march.direction",
     "'time', 'space' or 'static'"),
    (lambda d: d.update(gravity=[0.0, -9.81]), "gravity", "at least 3"),
])
def test_bad_config_exits_2_naming_the_key_before_any_computation(runner, tmp_path, edit, key,
                                                                  reason):
    import tomli_w

    data = small_free_beam()
    edit(data)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    result = runner.invoke(main, ["run", str(path), "--out", str(out)])
    assert result.exit_code == 2
    line = result.output.strip()
    assert "\n" not in line and "Traceback" not in result.output
    assert f"{key}: " in line and reason in line, line
    assert not out.exists()      # rejected before anything was computed or written
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert key in [p for p, _ in info.value.problems]


def test_a_space_march_of_time_midpoint_cells_is_refused(runner, tmp_path):
    """The seed's reconstruction (a space march) on time-midpoint cells would march the
    space-midpoint cell (refused by the library, docs/rectangle_lie.md): the config is refused
    naming ``quadrature``; on midpoint cells it is accepted."""
    import tomli_w

    data = tomllib.loads(runner.invoke(main, ["scenario", "show", "seed-beam"]).output)
    assert data["march"]["direction"] == "space"
    data["quadrature"] = "time-midpoint"
    path = tmp_path / "space.toml"
    path.write_text(tomli_w.dumps(data))
    result = runner.invoke(main, ["run", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and not (tmp_path / "out").exists()
    assert "quadrature: the space march of time-midpoint cells is not run" in result.output
    data["quadrature"] = "midpoint"
    assert parse_config(data).quadrature == "midpoint"


def test_all_problems_are_reported_at_once():
    data = small_free_beam(dt=0.0, N=1)
    data["material"]["E"] = -5.0
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    assert {p for p, _ in info.value.problems} == {"grid.dt", "grid.N", "material.E"}


def test_other_bad_input_exits_2(runner, tmp_path):
    unknown = runner.invoke(main, ["run", "no-such-scenario"])
    assert unknown.exit_code == 2 and "unknown scenario 'no-such-scenario'" in unknown.output
    missing = runner.invoke(main, ["run", str(tmp_path / "absent.toml")])
    assert missing.exit_code == 2 and "cannot read it" in missing.output
    broken = tmp_path / "broken.toml"
    broken.write_text("[grid\nN = 3\n")
    invalid = runner.invoke(main, ["run", str(broken)])
    assert invalid.exit_code == 2 and "not valid TOML" in invalid.output
    show = runner.invoke(main, ["scenario", "show", "nope"])
    assert show.exit_code == 2 and "unknown scenario" in show.output
    # values the schema admits one by one but the physics refuses together: E and G that
    # make Poisson's ratio E/(2G) - 1 = 4
    data = small_free_beam()
    data["material"] = {"E": 1e6, "G": 1e5, "rho": 1000.0}
    import tomli_w

    path = tmp_path / "auxetic.toml"
    path.write_text(tomli_w.dumps(data))
    refused = runner.invoke(main, ["run", str(path), "--out", str(tmp_path / "k")])
    assert refused.exit_code == 2 and "nu = E/(2G) - 1 = 4" in refused.output
    assert "Traceback" not in refused.output
    debug = runner.invoke(main, ["run", str(path), "--out", str(tmp_path / "k"), "--debug"])
    assert debug.exit_code != 0 and isinstance(debug.exception, ValueError)


def test_quadrature_selects_the_cell_of_a_scalar_run():
    from msvi.grid import RECTANGLE, TRIANGLE

    kink = builtin_config("sine-gordon-kink")
    assert build(kink).lagrangian.cell is TRIANGLE
    for quadrature in ("trapezoidal", "midpoint"):
        data = as_dict(kink)
        data["quadrature"] = quadrature
        assert build(parse_config(data)).lagrangian.cell is RECTANGLE
    data["quadrature"] = "simpson"
    with pytest.raises(ConfigError, match="quadrature: Input should be 'triangle'"):
        parse_config(data)


def test_stability_predict_reads_a_config(runner, tmp_path):
    """`msvi stability predict CONFIG.toml`: the wave scenario at c dt = ds sits on the Courant
    boundary of both marches: time stepping is stable for c dt <= ds, space stepping for
    c dt >= ds (1% either side)."""
    shown = runner.invoke(main, ["scenario", "show", "wave"]).output
    verdicts = {}
    for direction in ("time", "space"):
        for dt in ("0.0099", "0.01", "0.0101"):
            path = tmp_path / f"{direction}-{dt}.toml"
            path.write_text(shown.replace("N = 400", "N = 40").replace("A = 200", "A = 40")
                            .replace("dt = 0.01", f"dt = {dt}")
                            .replace('direction = "time"', f'direction = "{direction}"')
                            .replace('left = "exact"\nright = "exact"',
                                     'initial = "exact"\nfinal = "exact"'
                                     if direction == "space" else 'left = "exact"\nright = "exact"'))
            result = runner.invoke(main, ["stability", "predict", str(path), "--json"])
            assert result.exit_code == 0, result.output
            report = json.loads(result.output)
            assert report["problem"]["dt"] == float(dt)
            verdicts[direction, dt] = report["per_step_stable"]
    assert verdicts == {("time", "0.0099"): True, ("time", "0.01"): True,
                        ("time", "0.0101"): False, ("space", "0.0099"): False,
                        ("space", "0.01"): True, ("space", "0.0101"): True}
    bad = tmp_path / "bad.toml"
    bad.write_text(shown.replace("N = 400", "N = -4"))
    refused = runner.invoke(main, ["stability", "predict", str(bad)])
    assert refused.exit_code == 2 and "grid.N" in refused.output
