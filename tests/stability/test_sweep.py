"""Stability maps: a small wave map straddling both Courant boundaries, computed serially and
on a Dask LocalCluster of 2 workers; interruption and resumption."""

import json

import numpy as np
import pytest

from msvi.io.results import read_netcdf
from msvi.stability.problems import Problem
from msvi.stability.sweep import MapSpec, sweep


def _spec(**kw):
    # c dt/ds = 0.8 and 1.25: time stepping stable/unstable, space stepping the reverse
    base = Problem("wave", "time", dt=0.04, ds=0.05, N=20, A=20, c=1.0)
    return MapSpec(base, dts=(0.04, 0.0625), dss=(0.05,), param="direction",
                   values=("time", "space"), name="small", **kw)


def _values(ds):
    return {k: np.asarray(ds[k]) for k in ds.data_vars}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    folder = tmp_path_factory.mktemp("serial") / "m"
    return folder, sweep(_spec(), folder, serial=True, progress=False)


def test_serial_map_verdicts_and_files(serial):
    folder, res = serial
    assert res.complete and len(res.computed) == 4 and res.skipped == []
    ds = res.dataset
    # [direction, dt, ds]: time stepping unstable iff c dt > ds; space stepping iff c dt < ds
    assert ds["predicted_unstable"].values[:, :, 0].tolist() == [[0, 1], [1, 0]]
    assert ds["observed_unstable"].values[:, :, 0].tolist() == [[0, 1], [1, 0]]
    assert ds.attrs["agreement"] == 1.0
    back = read_netcdf(folder / "map.nc")
    assert np.array_equal(back["predicted_unstable"].values, ds["predicted_unstable"].values)
    with pytest.raises(FileExistsError, match="resume"):
        sweep(_spec(), folder, serial=True, progress=False)
    with pytest.raises(ValueError, match="different map"):
        sweep(_spec(seed=5), folder, serial=True, progress=False, resume=True)


def test_local_cluster_equals_serial_and_resume_skips_finished_cells(serial, tmp_path):
    spec = _spec()
    serial_folder, serial = serial
    # interrupted after 2 cells (a cell budget), then resumed on a LocalCluster of 2 workers
    first = sweep(spec, tmp_path / "dask", serial=True, progress=False, max_cells=2)
    assert not first.complete and len(first.computed) == 2
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "dask" / "cells").iterdir()}
    second = sweep(spec, tmp_path / "dask", n_workers=2, resume=True, progress=False)
    assert second.complete
    assert sorted(map(tuple, second.skipped)) == sorted(map(tuple, first.computed))
    assert sorted(map(tuple, second.computed)) == sorted(set(spec.cells()) - set(first.computed))
    for name, stamp in stamps.items():      # the finished cells were not rewritten
        assert (tmp_path / "dask" / "cells" / name).stat().st_mtime_ns == stamp
    a, b = _values(serial.dataset), _values(second.dataset)
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    for cell in spec.cells():
        name = "_".join(map(str, cell)) + ".json"
        x = json.loads((serial_folder / "cells" / name).read_text())
        y = json.loads((tmp_path / "dask" / "cells" / name).read_text())
        assert x == y
