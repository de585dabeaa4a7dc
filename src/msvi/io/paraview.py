"""ParaView export of a beam dataset: a ``.pvd`` collection of ``.vtp`` centerlines.

``write_paraview(ds, folder)`` writes, for each exported level ``j``, the VTK XML PolyData
file ``<name>_<j>.vtp``: the ``A + 1`` nodes ``r_a^j`` as points, joined by one polyline
``0, 1, ..., A``, with the point arrays

=================== ===== ===================================================================
array               comps meaning
=================== ===== ===================================================================
arclength           1     ``s_a`` [m]
d1, d2, d3          3     the section frame ``d_k = Λ_a^j E_k`` (world components)
curvature           3     ``Ω`` of the strain ``η = (Ω, Γ)`` [1/m], body components
shear_stretch       3     ``Γ`` [1], body components (``(0, 0, 1)`` unstrained)
angular_velocity    3     ``ω`` of the velocity ``ξ = (ω, v)`` [1/s], body components
linear_velocity     3     ``v`` [m/s], body components
velocity            3     ``Λ v`` [m/s], world components: the centroid velocity
=================== ===== ===================================================================

Strains belong to segments and velocities to time edges; they are put on the nodes by the
rule "the edge that starts at the node": node ``a`` takes segment ``a`` (the last node ``A``
repeats segment ``A-1``), level ``j`` takes the velocities ``ξ^j`` of the interval
``[t_j, t_{j+1}]`` (the last level ``N`` repeats ``ξ^{N-1}``). The file's ``FieldData``
holds ``TimeValue`` = ``t_j``. The collection ``<name>.pvd`` lists the files with their
times. ASCII format, numbers written as Python's shortest round-trip decimal (exact float64). No VTK
library is needed; every file is written atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .atomic import atomic_open
from .results import BEAM_KIND

__all__ = ["write_paraview", "exported_levels"]


def exported_levels(n_levels: int, stride: int) -> list[int]:
    """The levels ``0, stride, 2 stride, ...`` and always the last one, ``n_levels - 1``."""
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be a positive integer, got stride={stride!r}")
    levels = list(range(0, n_levels, int(stride)))
    if levels[-1] != n_levels - 1:
        levels.append(n_levels - 1)
    return levels


def _numbers(arr: np.ndarray) -> str:
    # repr: the shortest decimal string that reads back as the same float64
    return " ".join(map(repr, np.asarray(arr, dtype=np.float64).ravel().tolist()))


def _array(name: str, values: np.ndarray, indent: str) -> str:
    values = np.asarray(values, dtype=np.float64)
    comps = 1 if values.ndim == 1 else values.shape[1]
    return (f'{indent}<DataArray type="Float64" Name={quoteattr(name)} '
            f'NumberOfComponents="{comps}" format="ascii">\n'
            f"{indent}  {_numbers(values)}\n{indent}</DataArray>\n")


def _polydata(points: np.ndarray, point_data: dict[str, np.ndarray], time: float) -> str:
    n = points.shape[0]
    ind = "        "
    arrays = "".join(_array(name, values, ind) for name, values in point_data.items())
    connectivity = " ".join(str(i) for i in range(n))
    return (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n'
        "  <PolyData>\n"
        "    <FieldData>\n"
        '      <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">'
        f"{float(time)!r}</DataArray>\n"
        "    </FieldData>\n"
        f'    <Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="1" '
        'NumberOfStrips="0" NumberOfPolys="0">\n'
        '      <PointData Scalars="arclength" Vectors="velocity">\n'
        f"{arrays}"
        "      </PointData>\n"
        "      <Points>\n"
        f"{_array('Points', points, ind)}"
        "      </Points>\n"
        "      <Lines>\n"
        f'{ind}<DataArray type="Int64" Name="connectivity" format="ascii">\n'
        f"{ind}  {connectivity}\n{ind}</DataArray>\n"
        f'{ind}<DataArray type="Int64" Name="offsets" format="ascii">\n'
        f"{ind}  {n}\n{ind}</DataArray>\n"
        "      </Lines>\n"
        "    </Piece>\n"
        "  </PolyData>\n"
        "</VTKFile>\n"
    )


def write_paraview(dataset, folder: str | os.PathLike, stride: int = 1, *,
                   name: str = "beam") -> Path:
    """Write the beam ``dataset`` (from :func:`msvi.io.beam_dataset`) for ParaView.

    Writes ``folder/<name>_<j>.vtp`` for the levels ``j = 0, stride, 2 stride, ...`` and the
    last level ``N``, and the collection ``folder/<name>.pvd`` (open that one in ParaView).
    Returns the path of the ``.pvd`` file.
    """
    if dataset.attrs.get("msvi_kind") != BEAM_KIND:
        raise ValueError(f"write_paraview needs a beam dataset (msvi_kind={BEAM_KIND!r}), got "
                         f"msvi_kind={dataset.attrs.get('msvi_kind')!r}")
    if not name or any(c in name for c in '/\\<>&"'):
        raise ValueError(f"name must be a plain file name stem, got name={name!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)

    r = dataset["position"].transpose("time", "node", "component").values
    R = dataset["rotation"].transpose("time", "node", "component", "frame").values
    eta = dataset["eta"].transpose("time", "segment", "twist").values
    xi = dataset["xi"].transpose("cell_time", "node", "twist").values
    s = dataset["arclength"].values
    times = dataset["time"].values
    n_levels, n_nodes = r.shape[:2]
    seg_of_node = np.minimum(np.arange(n_nodes), n_nodes - 2)  # last node repeats A-1
    width = max(4, len(str(n_levels - 1)))

    entries = []
    for j in exported_levels(n_levels, stride):
        e = eta[j, seg_of_node]
        x = xi[min(j, n_levels - 2)]
        point_data = {
            "arclength": s,
            "d1": R[j, :, :, 0], "d2": R[j, :, :, 1], "d3": R[j, :, :, 2],
            "curvature": e[:, :3], "shear_stretch": e[:, 3:],
            "angular_velocity": x[:, :3], "linear_velocity": x[:, 3:],
            "velocity": np.einsum("aik,ak->ai", R[j], x[:, 3:]),
        }
        file_name = f"{name}_{j:0{width}d}.vtp"
        with atomic_open(folder / file_name, "w") as fh:
            fh.write(_polydata(r[j], point_data, times[j]))
        entries.append((float(times[j]), file_name))

    pvd = folder / f"{name}.pvd"
    lines = "".join(f'    <DataSet timestep="{t!r}" group="" part="0" '
                    f"file={quoteattr(f)}/>\n" for t, f in entries)
    with atomic_open(pvd, "w") as fh:
        fh.write('<?xml version="1.0"?>\n'
                 '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">\n'
                 "  <Collection>\n" + lines + "  </Collection>\n</VTKFile>\n")
    return pvd
