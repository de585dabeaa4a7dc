"""The geometrically exact beam in SE(3) (Sec. 5)."""

from .density import E6, Beam
from .damped_modes import DampedModes, damped_modes
from .diagnostics import energy_and_scale, momentum_maps, space_energy, strain_range, time_energy
from .loads import BeamLoads, Damping, DistributedLoad, Function, PointLoad, Table, work
from .section import CrossSection, Material
from .seed import XI_0, XI_1, seed_end_motion
from .shapes import advance, from_strain, straight
from .statics import StaticSolution, cantilever_equilibrium

__all__ = ["E6", "Beam", "BeamLoads", "CrossSection", "Damping", "DampedModes",
           "DistributedLoad", "Function", "Material", "PointLoad", "StaticSolution", "Table",
           "advance", "cantilever_equilibrium", "damped_modes", "energy_and_scale",
           "from_strain", "momentum_maps", "seed_end_motion", "space_energy", "straight",
           "strain_range", "time_energy", "work", "XI_0", "XI_1"]
