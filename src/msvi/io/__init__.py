"""Results: NetCDF datasets (through xarray), ParaView export, atomic file writes.

``beam_dataset`` / ``scalar_dataset`` turn a :class:`~msvi.Solution` into a labelled
:class:`xarray.Dataset`; ``write_netcdf`` / ``read_netcdf`` store it exactly;
``write_paraview`` writes a ``.pvd`` collection of ``.vtp`` centerlines. Every writer goes
through :func:`atomic_write`. See ``docs/outputs.md``.
"""

from .atomic import atomic_open, atomic_path, atomic_write
from .paraview import write_paraview
from .results import (
    BEAM_KIND,
    COMPONENTS,
    FRAME,
    SCALAR_KIND,
    TWIST,
    beam_dataset,
    dataset_config,
    dataset_kind,
    march_direction,
    read_netcdf,
    scalar_dataset,
    write_netcdf,
)

__all__ = [
    "BEAM_KIND",
    "COMPONENTS",
    "FRAME",
    "SCALAR_KIND",
    "TWIST",
    "atomic_open",
    "atomic_path",
    "atomic_write",
    "beam_dataset",
    "dataset_config",
    "dataset_kind",
    "march_direction",
    "read_netcdf",
    "scalar_dataset",
    "write_netcdf",
    "write_paraview",
]
