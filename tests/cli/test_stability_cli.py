"""`msvi stability map` from the command line: an interrupted map resumes, and the finished
map is a NetCDF file and a figure."""

from __future__ import annotations

import xarray as xr
from click.testing import CliRunner

from msvi.cli import main


def test_stability_map_command_resumes_and_writes_the_map(tmp_path):
    out = tmp_path / "wave-map"
    args = ["stability", "map", "--model", "wave", "--N", "12", "--A", "12", "--dt-range",
            "0.05", "0.2", "2", "--ds-range", "0.1", "0.1", "1", "--param", "direction",
            "--values", "time,space", "--serial", "--out", str(out)]
    runner = CliRunner()
    first = runner.invoke(main, [*args, "--max-cells", "2"])
    assert first.exit_code == 0, first.output
    assert "2 cells computed, 0 already done; 2/4" in first.output and "--resume" in first.output
    again = runner.invoke(main, args)                  # without --resume: refused, kept
    assert again.exit_code != 0 and "resume" in again.output
    second = runner.invoke(main, [*args, "--resume"])
    assert second.exit_code == 0, second.output
    assert "2 cells computed, 2 already done; 4/4" in second.output
    assert "agreement of predicted and observed verdicts: 100.0%" in second.output
    with xr.open_dataset(out / "map.nc") as ds:
        assert ds.attrs["cells"] == 4 and ds.attrs["cells_done"] == 4
        # c dt/ds = 0.5 and 2: space stepping unstable at the first, time stepping at the second
        unstable = ds["predicted_unstable"].sel(ds=0.1)
        assert unstable.sel(param="space").values.tolist() == [1, 0]
        assert unstable.sel(param="time").values.tolist() == [0, 1]
    assert (out / "map.png").stat().st_size > 10_000
