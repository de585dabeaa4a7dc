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

from msvi.stability.figure import map_figure
from msvi.stability.maps import MAPS
from msvi.stability.sweep import sweep

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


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
