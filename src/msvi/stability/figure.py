"""The figure of a stability map: predicted amplification, predicted boundary, observed
verdicts and the cells where they disagree (matplotlib, Agg backend)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["map_figure"]


def map_figure(dataset, path) -> Path:
    """Draw one panel per value of the map's parameter over ``(Δt, Δs)``, log axes.

    Colour: predicted ``log10 G``; black line: the predicted boundary ``G = K``; markers: the
    observed verdicts (``o`` stable, ``x`` unstable); red squares: disagreements. Scalar maps
    also show the Courant line ``c Δt = Δs``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = json.loads(dataset.attrs["spec"])
    K = float(dataset.attrs["threshold"])
    values = list(dataset["param"].values)
    dts, dss = np.asarray(dataset["dt"]), np.asarray(dataset["ds"])
    fig, axes = plt.subplots(1, len(values), figsize=(5.2 * len(values), 4.4), squeeze=False)
    logK = np.log10(K)
    for ax, p in zip(axes[0], range(len(values))):
        g = np.asarray(dataset["predicted_log10_amplification"][p]).T   # (ds, dt)
        shown = np.clip(np.where(np.isinf(g), 99.0, g), 0.0, 3 * logK)   # NaN: not computed
        mesh = ax.pcolormesh(dts, dss, shown, shading="nearest", cmap="viridis",
                             vmin=0.0, vmax=3 * logK)
        if (min(g.shape) >= 2 and not np.any(np.isnan(g))
                and np.min(g) < logK < np.max(g)):
            ax.contour(dts, dss, shown, levels=[logK], colors="k", linewidths=1.5)
        pu = np.asarray(dataset["predicted_unstable"][p])
        ou = np.asarray(dataset["observed_unstable"][p])
        T, S = np.meshgrid(dts, dss, indexing="ij")
        sel = ou == 0
        ax.scatter(T[sel], S[sel], marker="o", s=18, facecolors="none", edgecolors="w",
                   linewidths=1.0, label="observed stable")
        sel = ou == 1
        ax.scatter(T[sel], S[sel], marker="x", s=18, color="w", linewidths=1.0,
                   label="observed unstable")
        bad = (pu >= 0) & (ou >= 0) & (pu != ou)
        if np.any(bad):
            ax.scatter(T[bad], S[bad], marker="s", s=70, facecolors="none", edgecolors="r",
                       linewidths=1.5, label="disagreement")
        base = spec["base"]
        if base["model"] != "beam":
            c = 1.0 if base["model"] == "sine-gordon" else float(base["c"])
            line = np.geomspace(dts.min(), dts.max(), 50)
            ax.plot(line, c * line, "--", color="orange", label="c Δt = Δs")
            ax.set_ylim(dss.min() * 0.97, dss.max() * 1.03)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Δt")
        ax.set_ylabel("Δs")
        name = dataset.attrs.get("param_name") or ""
        mask = (pu >= 0) & (ou >= 0)
        agree = 100.0 * np.mean(pu[mask] == ou[mask]) if np.any(mask) else float("nan")
        ax.set_title(f"{base['model']}: {name} = {values[p]}  (agree {agree:.1f}%)")
        fig.colorbar(mesh, ax=ax, label="predicted log10 G")
    axes[0][0].legend(loc="lower left", fontsize=7, framealpha=0.6)
    fig.suptitle(f"{dataset.attrs.get('name', 'map')}: unstable iff G > K = {K:g} "
                 f"(black line: predicted G = K)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
