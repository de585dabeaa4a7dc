"""Stability maps of docs/stability.md: predicted and observed verdicts over (dt, ds).

    python studies/stability_maps.py [wave|sine-gordon|beam ...] [--out msvi-output/stability]
                                     [--workers 2] [--scheduler ADDRESS] [--resume]

Each map is computed on Dask (a LocalCluster by default), kept cell by cell in
``OUT/<map>/cells`` (an interrupted run continues with ``--resume``), merged into
``OUT/<map>/map.nc`` and drawn to ``docs/figures/stability_<map>.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from msvi.stability.figure import map_figure
from msvi.stability.problems import Problem
from msvi.stability.sweep import MapSpec, sweep

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def wave_map() -> MapSpec:
    """Wave equation, c = 1: time stepping (A = 16 intervals, 60 steps) and space stepping
    (N = 16, 60 steps), natural sides; c dt/ds from 0.6 to 1.65 (15 x 14 cells each)."""
    base = Problem("wave", "time", dt=0.05, ds=0.05, N=61, A=16, c=1.0)
    return MapSpec(base, tuple(np.geomspace(0.036, 0.066, 15)),
                   tuple(np.geomspace(0.04, 0.06, 14)), param="direction",
                   values=("time", "space"), name="wave")


def sine_gordon_map() -> MapSpec:
    """Sine-Gordon about the vacuum phi = 0: time stepping over T = 6 (A = 40), space
    stepping over L = 6 (N = 40)."""
    base = Problem("sine-gordon", "time", dt=0.1, ds=0.1, N=40, A=40)
    return MapSpec(base, tuple(np.geomspace(0.05, 0.2, 12)), tuple(np.geomspace(0.05, 0.2, 12)),
                   param="direction", values=("time", "space"), name="sine-gordon")


def beam_map() -> MapSpec:
    """The seed's beam (L = 0.8 m, 1 cm square, natural conditions at j = 0, N, N = 24 time
    intervals), space stepping, steel and rubber; dt from 1 ms to 3 s, ds from 5 mm to 8 cm."""
    base = Problem("beam", "space", dt=0.04, ds=0.02, N=24, A=40, material="steel")
    return MapSpec(base, tuple(np.geomspace(1e-3, 3.0, 12)), tuple(np.geomspace(0.005, 0.08, 9)),
                   param="material", values=("steel", "rubber"), length=0.8, name="beam")


MAPS = {"wave": wave_map, "sine-gordon": sine_gordon_map, "beam": beam_map}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", default=list(MAPS), choices=list(MAPS))
    parser.add_argument("--out", default="msvi-output/stability")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    for name in args.maps:
        spec = MAPS[name]()
        folder = Path(args.out) / name
        result = sweep(spec, folder, scheduler=args.scheduler, n_workers=args.workers,
                       resume=args.resume)
        ds = result.dataset
        print(f"{name}: {ds.attrs['cells_done']}/{ds.attrs['cells']} cells, agreement "
              f"{100 * ds.attrs['agreement']:.1f}%")
        if result.complete:
            FIGURES.mkdir(parents=True, exist_ok=True)
            map_figure(ds, FIGURES / f"stability_{name}.png")


if __name__ == "__main__":
    main()
