"""Figures of msvi results, drawn from a result :class:`xarray.Dataset` alone.

Every function takes a dataset made by :func:`msvi.io.beam_dataset` or
:func:`msvi.io.scalar_dataset` (or read back by :func:`msvi.io.read_netcdf`, so that
``msvi plot DIR`` can redraw from ``solution.nc``) and a path, writes a PNG atomically and
returns the path. Matplotlib is used through its object API on the Agg canvas: no display,
no pyplot state.

Beam (the paper's Figs. 4-8):

* :func:`plot_node_trajectories` (Figs. 4, 5): the trajectory ``r_a(t)`` of chosen nodes,
  one 3D panel per node, with the cross-section drawn at a few times;
* :func:`plot_snapshots` (Fig. 7): the reconstructed beam ``r(s)`` with its sections at
  chosen times, one panel per time, common axes;
* :func:`plot_space_momentum` (Fig. 6): ``E_N`` and the six components of ``J_N`` against the
  space step ``a``; :func:`plot_time_momentum`: ``E_L`` and ``J_L`` against ``t``;
* :func:`plot_energy_error` (Fig. 8): ``(E - E^0)/|E^0|`` against ``t`` (``E_L``, time
  stepping) or against ``a`` (``E_N``, space stepping).

Scalar fields: :func:`plot_spacetime` (the image of ``φ(t, s)``) and
:func:`plot_energy_error`. :func:`plot_all` picks the figures for the kind of dataset.

3D axes have equal scales on x, y and z (a cube around the data), so the beam is not
distorted. Cross-sections are drawn as squares spanned by ``d1, d2``, enlarged to a fixed
fraction of the panel (the real 1 cm section would be invisible on a 0.8 m beam); the edge
along ``d1`` is red, along ``d2`` green, and a blue tick shows ``d3``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .io.atomic import atomic_write
from .io.results import BEAM_KIND, SCALAR_KIND, TWIST, dataset_kind

__all__ = [
    "plot_equilibrium",
    "plot_node_trajectories",
    "plot_snapshots",
    "plot_space_momentum",
    "plot_time_momentum",
    "plot_energy_error",
    "plot_spacetime",
    "plot_all",
]

DPI = 150
SECTION_FRACTION = 0.04  # half-width of a drawn section, as a fraction of the panel's size
_FRAME_COLORS = ("tab:red", "tab:green", "tab:blue")
_TWIST_LABELS = {
    "J": ("$J^1$ ($\\omega_1$)", "$J^2$ ($\\omega_2$)", "$J^3$ ($\\omega_3$)",
          "$J^4$ ($v_1$)", "$J^5$ ($v_2$)", "$J^6$ ($v_3$)"),
}


# --------------------------------------------------------------------------------------------
# helpers


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | os.PathLike) -> Path:
    path = Path(path)
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))


def _require(dataset, kind: str, names: Sequence[str]) -> None:
    found = dataset_kind(dataset)
    if found != kind:
        raise ValueError(f"this figure needs a {kind} dataset, got msvi_kind={found!r}")
    missing = [n for n in names if n not in dataset.variables]
    if missing:
        raise KeyError(f"the dataset lacks the variables {missing}")


def _units(dataset, name: str) -> str:
    return str(dataset[name].attrs.get("units", ""))


def _label(text: str, units: str) -> str:
    return f"{text} [{units}]" if units and units != "1" else (f"{text} [-]" if units else text)


def _cube(ax, points: np.ndarray) -> float:
    """Equal scales: a cube around ``points`` (..., 3). Returns its edge length."""
    pts = np.asarray(points).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    edge = float(max((hi - lo).max(), 1e-12)) * 1.08
    ax.set_xlim(centre[0] - edge / 2, centre[0] + edge / 2)
    ax.set_ylim(centre[1] - edge / 2, centre[1] + edge / 2)
    ax.set_zlim(centre[2] - edge / 2, centre[2] + edge / 2)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.88)
    for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y"), (ax.zaxis, "z")):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_label_text(f"{name} [m]", fontsize=8)
        axis.labelpad = 2
    ax.tick_params(labelsize=7, pad=0)
    return edge


def _sections(ax, r: np.ndarray, R: np.ndarray, half: float, alpha: float = 0.35) -> None:
    """Squares ``r ± half d1 ± half d2`` for points ``r`` (n, 3) and rotations ``R`` (n, 3, 3)."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    d1, d2, d3 = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    c = [r + half * (s1 * d1 + s2 * d2) for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    quads = np.stack(c, axis=1)  # (n, 4, 3)
    ax.add_collection3d(Poly3DCollection(quads, facecolor="0.75", edgecolor="0.3",
                                         linewidth=0.4, alpha=alpha))
    edges = [np.stack([c[0], c[1]], axis=1), np.stack([c[0], c[3]], axis=1),
             np.stack([r, r + 1.5 * half * d3], axis=1)]
    for seg, color in zip(edges, _FRAME_COLORS, strict=True):
        ax.add_collection3d(Line3DCollection(seg, colors=color, linewidths=1.0))


def _sym(name: str) -> str:
    """``"E_L"`` -> ``"E_{L}"`` for mathtext."""
    base, _, sub = name.partition("_")
    return f"{base}_{{{sub}}}" if sub else base


def _section_half(edge: float, fraction: float = SECTION_FRACTION) -> float:
    return fraction * edge


def _pick(values: np.ndarray, wanted: Sequence[float] | None, count: int) -> list[int]:
    """Indices of the entries of ``values`` nearest to ``wanted`` (default: ``count`` evenly
    spaced entries, first and last included)."""
    n = len(values)
    if wanted is None:
        return sorted({int(round(x)) for x in np.linspace(0, n - 1, min(count, n))})
    idx = [int(np.argmin(np.abs(values - float(w)))) for w in wanted]
    if not idx:
        raise ValueError("choose at least one time")
    return idx


def _direction(dataset) -> str:
    direction = dataset.attrs.get("direction")
    if direction not in ("time", "space", "spacetime"):
        method = str(dataset.attrs.get("method", ""))
        direction = "space" if "space stepping" in method else "time"
    return direction


def _title(dataset) -> str:
    method = dataset.attrs.get("method", "")
    try:
        config = json.loads(dataset.attrs.get("config", "null"))
    except ValueError:
        config = None
    if isinstance(config, dict):
        for key in ("scenario", "name", "model"):
            if isinstance(config.get(key), str):
                method = f"{config[key]}, {method}"
                break
    N, A = dataset.attrs.get("grid_N"), dataset.attrs.get("grid_A")
    dt, ds = dataset.attrs.get("grid_dt"), dataset.attrs.get("grid_ds")
    text = f"{method}: N = {N}, A = {A}, Δt = {dt:g}, Δs = {ds:g}" if dt is not None else method
    if dataset.attrs.get("msvi_kind") == BEAM_KIND and "beam" in dataset.attrs:
        beam = json.loads(dataset.attrs["beam"])
        text += f" ({beam['material']['name']}, {beam['section']['name']})"
    return text


# --------------------------------------------------------------------------------------------
# beam


def plot_node_trajectories(dataset, path, nodes: Sequence[int] | None = None,
                           n_sections: int = 8) -> Path:
    """Figs. 4-5: the trajectory ``{r_a^j, j = 0..N}`` of each chosen node ``a`` (one 3D
    panel each, default four nodes evenly spread to the free end ``a = A``), with the
    cross-section ``(d1, d2)`` drawn at ``n_sections`` evenly spaced times; the trajectory is
    coloured from the first time (dark) to the last (light)."""
    _require(dataset, BEAM_KIND, ("position", "rotation"))
    r = dataset["position"].transpose("time", "node", "component").values
    R = dataset["rotation"].transpose("time", "node", "component", "frame").values
    s = dataset["arclength"].values
    t = dataset["time"].values
    A = r.shape[1] - 1
    if nodes is None:
        nodes = sorted({int(round(x)) for x in np.linspace(A / 4, A, 4)})
    nodes = [int(a) for a in nodes]
    for a in nodes:
        if not 0 <= a <= A:
            raise ValueError(f"node index {a} outside 0..{A}")
    levels = _pick(t, None, n_sections)
    cols = 2 if len(nodes) == 4 else min(len(nodes), 3)
    rows = -(-len(nodes) // cols)
    fig = _figure(4.4 * cols + 0.8, 4.2 * rows + 0.4)
    for k, a in enumerate(nodes):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        path_a = r[:, a]
        edge = _cube(ax, path_a)
        pts = path_a.reshape(-1, 1, 3)
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        segs = np.concatenate([pts[:-1], pts[1:]], axis=1)
        lc = Line3DCollection(segs, cmap="viridis", linewidths=1.4)
        lc.set_array(0.5 * (t[:-1] + t[1:]))
        ax.add_collection3d(lc)
        _sections(ax, path_a[levels], R[levels, a], _section_half(edge))
        ax.set_title(f"node a = {a}, s = {s[a]:.3g} m", fontsize=9)
    fig.colorbar(lc, ax=fig.axes, shrink=0.6, label="t [s]")
    fig.suptitle("trajectories of cross-sections  " + _title(dataset), fontsize=9)
    return _save(fig, path)


def plot_snapshots(dataset, path, times: Sequence[float] | None = None,
                   n_sections: int = 11) -> Path:
    """Fig. 7: the beam at chosen times [s] (default six evenly spaced levels): the
    centerline through the nodes and ``n_sections`` cross-sections along it, one 3D panel per
    time, all panels with the same cube of axes (the whole motion's bounding box)."""
    _require(dataset, BEAM_KIND, ("position", "rotation"))
    r = dataset["position"].transpose("time", "node", "component").values
    R = dataset["rotation"].transpose("time", "node", "component", "frame").values
    t = dataset["time"].values
    levels = _pick(t, times, 6)
    A = r.shape[1] - 1
    nodes = sorted({int(round(x)) for x in np.linspace(0, A, min(n_sections, A + 1))})
    cols = min(len(levels), 3)
    rows = -(-len(levels) // cols)
    fig = _figure(3.8 * cols, 3.7 * rows + 0.4)
    everything = r[levels]
    for k, j in enumerate(levels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        edge = _cube(ax, everything)
        ax.plot(*r[j].T, color="k", linewidth=1.5)
        ax.scatter(*r[j, 0], color="tab:orange", s=12, depthshade=False, label="s = 0")
        _sections(ax, r[j, nodes], R[j, nodes], _section_half(edge, 0.03))
        ax.set_title(f"t = {t[j]:.4g} s", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("beam snapshots  " + _title(dataset), fontsize=9)
    return _save(fig, path)


def _momentum_figure(dataset, path, energy: str, momentum: str, coord: str, xlabel: str,
                     title: str) -> Path:
    E = dataset[energy].values
    J = dataset[momentum].transpose(..., "twist").values
    x = dataset[coord].values
    scale_name = f"{momentum}_scale"
    fig = _figure(11.0, 6.4)
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    ax.plot(x, E, color="k", marker="." if len(x) <= 60 else None)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(_label(f"${_sym(energy)}$", _units(dataset, energy)))
    ax.set_title(f"energy ${_sym(energy)}$", fontsize=9)
    ax = axes[0, 1]
    labels = _TWIST_LABELS["J"]
    if scale_name in dataset.variables:
        scale = dataset[scale_name].transpose(..., "twist").values.max(axis=0)
        for i in range(6):
            dev = (J[:, i] - J[0, i]) / scale[i] if scale[i] > 0 else np.zeros_like(J[:, i])
            ax.plot(x, dev, label=labels[i], linewidth=1.0)
        base, sub = momentum.split("_")
        ax.set_ylabel(f"$({base}_{{{sub},i}} - {base}_{{{sub},i}}^0)\\,/\\,"
                      f"\\mathrm{{scale}}_i$")
        ax.set_title(f"change of ${_sym(momentum)}$ relative to the magnitude of its terms",
                     fontsize=9)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    else:
        ax.set_visible(False)
    ax.set_xlabel(xlabel)
    ax.legend(fontsize=7, ncol=2)
    units_ang = dataset[momentum].attrs.get("units_angular", "")
    units_lin = dataset[momentum].attrs.get("units_linear", "")
    for col, (sl, u, kind) in enumerate(((slice(0, 3), units_ang, "angular"),
                                         (slice(3, 6), units_lin, "linear"))):
        ax = axes[1, col]
        for i in range(sl.start, sl.stop):
            ax.plot(x, J[:, i], label=labels[i], linewidth=1.2)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(_label(f"${_sym(momentum)}$ {kind}", u))
        ax.legend(fontsize=7)
        ax.set_title(f"${_sym(momentum)}$, {kind} components ({TWIST[sl.start][:-1]})", fontsize=9)
    fig.suptitle(title + "  " + _title(dataset), fontsize=9)
    return _save(fig, path)


def plot_space_momentum(dataset, path) -> Path:
    """Fig. 6: ``E_N`` (5.5) and the six components of ``J_N`` (4.16) against the space step
    ``a``, with the change of each ``J_N`` component since ``a = 0`` divided by the largest sum
    of the magnitudes of its terms (round-off level when ``J_N`` is conserved: space stepping
    with zero momentum at ``j = 0, N``)."""
    _require(dataset, BEAM_KIND, ("E_N", "J_N"))
    return _momentum_figure(dataset, path, "E_N", "J_N", "segment", "space step a",
                            "space evolution: energy and momentum map")


def plot_time_momentum(dataset, path) -> Path:
    """``E_L`` (5.4) and the six components of ``J_L`` (4.16) against time ``t`` (the spatial
    angular and linear momentum; conserved by time stepping with free ends)."""
    _require(dataset, BEAM_KIND, ("E_L", "J_L"))
    return _momentum_figure(dataset, path, "E_L", "J_L", "cell_time", "t [s]",
                            "time evolution: energy and momentum map")


def _relative(E: np.ndarray, reference: int = 0) -> tuple[np.ndarray, str]:
    if not -len(E) <= reference < len(E):
        raise ValueError(f"reference index {reference} outside 0..{len(E) - 1}")
    E0 = E[reference]
    if E0 != 0:
        return (E - E0) / abs(E0), "|E^0|"
    top = np.abs(E).max()
    return ((E - E0) / top if top > 0 else E - E0), "max|E|"


def plot_energy_error(dataset, path, direction: str | None = None, reference: int = 0) -> Path:
    """Fig. 8: the relative energy error ``(E - E^0)/|E^0|``.

    Beam: ``E_L`` against ``t`` for time stepping, ``E_N`` against the space step ``a`` for
    space stepping (``direction``: ``"time"`` or ``"space"``, default from the dataset's
    method). Scalar field: its ``energy`` against ``t``. ``E^0`` is the value at the index
    ``reference`` (default the first level or slice, as in the paper); divides by ``max|E|``
    where ``E^0 = 0``.
    """
    kind = dataset_kind(dataset)
    direction = direction or _direction(dataset)
    if direction not in ("time", "space", "spacetime"):
        raise ValueError(f"direction must be 'time' or 'space', got {direction!r}")
    if kind == SCALAR_KIND:
        _require(dataset, SCALAR_KIND, ("energy",))
        da = dataset["energy"]
        x = dataset[da.dims[0]].values
        xlabel, name = _label("t", _units(dataset, da.dims[0])), "E"
    elif direction == "space":
        _require(dataset, BEAM_KIND, ("E_N",))
        da, x, xlabel, name = dataset["E_N"], dataset["segment"].values, "space step a", "E_N"
    else:
        _require(dataset, BEAM_KIND, ("E_L",))
        da, x, xlabel, name = dataset["E_L"], dataset["cell_time"].values, "t [s]", "E_L"
    rel, by = _relative(da.values, reference)
    fig = _figure(7.0, 4.0)
    ax = fig.subplots()
    ax.plot(x, rel, color="tab:blue", linewidth=1.0, marker="." if len(x) <= 60 else None)
    ax.axhline(0.0, color="0.6", linewidth=0.6)
    ax.set_xlabel(xlabel)
    sym = _sym(name)
    denominator = f"|{sym}^0|" if by == "|E^0|" else f"\\max|{sym}|"
    ax.set_ylabel(f"$({sym} - {sym}^0)\\,/\\,{denominator}$")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    title = _title(dataset)
    if len(title) > 80:   # the figure is narrow: the grid on its own line
        title = title.replace(": N =", ":\nN =", 1)
    ax.set_title(f"relative error of ${sym}$ ({'space' if direction == 'space' else 'time'} "
                 f"evolution)\n" + title, fontsize=9)
    ax.grid(True, linewidth=0.3)
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# scalar fields


def plot_spacetime(dataset, path, cmap: str = "viridis") -> Path:
    """The image of ``φ_a^j``: ``t`` horizontal, ``s`` vertical, with a colour bar."""
    _require(dataset, SCALAR_KIND, ("phi",))
    phi = dataset["phi"].transpose("time", "node").values
    t = dataset["time"].values
    s = dataset["arclength"].values
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    ds = s[1] - s[0] if len(s) > 1 else 1.0
    fig = _figure(8.0, 4.6)
    ax = fig.subplots()
    image = ax.imshow(phi.T, origin="lower", aspect="auto", cmap=cmap, interpolation="nearest",
                      extent=(t[0] - dt / 2, t[-1] + dt / 2, s[0] - ds / 2, s[-1] + ds / 2))
    ax.set_xlabel(_label("t", _units(dataset, "time")))
    ax.set_ylabel(_label("s", _units(dataset, "arclength")))
    fig.colorbar(image, ax=ax, label=_label("φ", _units(dataset, "phi")))
    ax.set_title("field φ(t, s)  " + _title(dataset), fontsize=9)
    return _save(fig, path)


# --------------------------------------------------------------------------------------------


def plot_all(dataset, folder: str | os.PathLike) -> list[Path]:
    """Every figure that fits the dataset, written into ``folder``; returns their paths.

    Beam: ``trajectories.png``, ``snapshots.png``, ``space_energy_momentum.png``,
    ``time_energy_momentum.png``, ``energy_error.png``. Scalar field: ``spacetime.png`` and,
    when the dataset has an energy, ``energy_error.png``.
    """
    folder = Path(folder)
    kind = dataset_kind(dataset)
    if kind == BEAM_KIND:
        nodes, times = dataset.attrs.get("figure_nodes"), dataset.attrs.get("figure_times")
        A = dataset.sizes["node"] - 1
        if nodes is not None:   # the nodes asked for that the run reached
            nodes = [int(a) for a in np.atleast_1d(nodes) if int(a) <= A] or None
        if times is not None:
            times = [float(t) for t in np.atleast_1d(times)]
        return [plot_node_trajectories(dataset, folder / "trajectories.png", nodes=nodes),
                plot_snapshots(dataset, folder / "snapshots.png", times=times),
                plot_space_momentum(dataset, folder / "space_energy_momentum.png"),
                plot_time_momentum(dataset, folder / "time_energy_momentum.png"),
                plot_energy_error(dataset, folder / "energy_error.png")]
    out = [plot_spacetime(dataset, folder / "spacetime.png")]
    if "energy" in dataset.variables:
        out.append(plot_energy_error(dataset, folder / "energy_error.png"))
    return out


def plot_equilibrium(dataset, path) -> Path:
    """The centre line of a static equilibrium (``static_dataset``) at every load step,
    projected on the plane of the two coordinates it spreads most in, the final one darkest
    (its tip marked)."""
    _require(dataset, "beam equilibrium", ("position", "load_factor"))
    r = np.asarray(dataset["position"].values)            # (K, A+1, 3)
    spread = np.ptp(r.reshape(-1, 3), axis=0)
    first, second = np.argsort(spread)[::-1][:2]
    names = ["x", "y", "z"]
    fig = _figure(6.4, 4.8)
    ax = fig.add_subplot(1, 1, 1)
    K = r.shape[0]
    for k in range(K):
        shade = 0.25 + 0.75 * (k + 1) / K
        label = f"λ = {float(dataset['load_factor'].values[k]):.3g}" if K <= 8 or k == K - 1 \
            else None
        ax.plot(r[k, :, first], r[k, :, second], "-", color=(0.1, 0.2, 0.6, shade), lw=1.5,
                label=label)
    ax.plot(r[-1, -1, first], r[-1, -1, second], "o", color="black", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_label(names[first], "m"))
    ax.set_ylabel(_label(names[second], "m"))
    ax.set_title(f"{dataset.attrs.get('title', 'equilibrium')}: the load steps")
    ax.legend(fontsize="small", loc="best")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_reconstruction_error(errors: dict, ds: float, times, path) -> Path:
    """The error of a reconstruction against its truth (:func:`msvi.models.beam.reconstruction.
    errors`): the largest position [m] and rotation [rad] error over time against arclength,
    and the error of the free end (the last slice reached) against time."""
    pos, rot = np.asarray(errors["position"]), np.asarray(errors["rotation"])
    s = ds * np.arange(pos.shape[1])
    t = np.asarray(times)[: pos.shape[0]]
    fig = _figure(9.0, 3.6)
    axes = fig.subplots(1, 2)
    tiny = 1e-300
    for values, label, style in ((pos, "position [m]", "-o"), (rot, "rotation [rad]", "-s")):
        axes[0].semilogy(s[1:], np.maximum(values.max(axis=0)[1:], tiny), style, ms=3,
                         label=label)
        axes[1].semilogy(t, np.maximum(values[:, -1], tiny), style, ms=3, label=label)
    axes[0].set_xlabel("arclength s [m]")
    axes[0].set_title("largest error over time, per section", fontsize=9)
    axes[1].set_xlabel("time t [s]")
    axes[1].set_title(f"error of the last section reached (s = {s[-1]:.3g} m)", fontsize=9)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("reconstruction by space stepping against the time-stepping truth", fontsize=9)
    return _save(fig, path)
