"""The maps of docs/stability.md: predicted and observed verdicts agree (slow: hundreds of
nonlinear marches). ``MSVI_STABILITY_DIR=folder`` reuses (and completes) the cells of a
previous sweep of the same maps, e.g. those of ``studies/stability_maps.py``."""

import os
from pathlib import Path

import numpy as np
import pytest

from msvi.stability.maps import beam_map, wave_map
from msvi.stability.sweep import sweep

pytestmark = pytest.mark.slow


def _run(spec, tmp_path):
    root = os.environ.get("MSVI_STABILITY_DIR")
    folder = Path(root) / spec.name if root else tmp_path / spec.name
    return sweep(spec, folder, n_workers=2, resume=True, progress=False).dataset


def test_wave_map_agreement(tmp_path):
    ds = _run(wave_map(), tmp_path)
    assert ds.attrs["cells_done"] == ds.attrs["cells"] >= 200
    assert ds.attrs["agreement"] >= 0.98
    # it straddles both boundaries: each direction has stable and unstable cells
    for p in range(2):
        v = np.asarray(ds["predicted_unstable"][p])
        assert 0 < v.sum() < v.size


def test_beam_map_agreement(tmp_path):
    ds = _run(beam_map(), tmp_path)
    assert ds.attrs["cells_done"] == ds.attrs["cells"] >= 200
    assert ds.attrs["agreement"] >= 0.95
    for p in range(2):
        v = np.asarray(ds["predicted_unstable"][p])
        assert 0 < v.sum() < v.size
