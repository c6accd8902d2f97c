"""Plots of runs: the trace (exposure, gain, metric, mean intensity, light) and a contact
sheet of sampled frames per controller (like the paper's figure 8). matplotlib (a default
dependency) is imported lazily."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_traces", "contact_sheet", "plot_landscapes", "plot_gp_estimate"]


def _pyplot():
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plots need matplotlib (a dependency of gcac): pip install matplotlib") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_traces(traces, path, *, title: str = "") -> None:
    """Write a 5-panel figure: exposure (ms), gain (dB), metric, mean intensity, light.

    Parameters
    ----------
    traces : sequence of Trace
        One line per controller.
    path : str or Path
        Output image (PNG).
    """
    plt = _pyplot()
    fig, axes = plt.subplots(5, 1, figsize=(9, 10), sharex=True)
    panels = (("exposure_us", "exposure [ms]", 1e-3), ("gain_db", "gain [dB]", 1.0),
              ("metric", "NEWG of the frame", 1.0), ("mean_intensity", "mean intensity", 1.0))
    for trace in traces:
        if not trace.rows:
            continue
        x = trace.column("frame")
        for ax, (col, label, scale) in zip(axes, panels):
            ax.plot(x, trace.column(col) * scale, label=trace.controller, lw=1.2)
            ax.set_ylabel(label)
    light = traces[0].column("light") if traces and traces[0].rows else np.array([])
    if light.size and np.any(np.isfinite(light)):
        axes[4].plot(traces[0].column("frame"), light, color="k", lw=1.2)
    axes[4].set_ylabel("scene light")
    axes[4].set_xlabel("frame")
    axes[3].axhspan(0.25, 0.75, color="0.9", zorder=0)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def contact_sheet(traces, path, *, columns: int = 8) -> None:
    """Write a grid of sampled frames: one row per controller, ``columns`` samples each."""
    plt = _pyplot()
    traces = [t for t in traces if t.samples]
    if not traces:
        raise ValueError("no sampled frames to show")
    cols = min(columns, max(len(t.samples) for t in traces))
    fig, axes = plt.subplots(len(traces), cols, figsize=(1.9 * cols, 1.6 * len(traces) + 0.3),
                             squeeze=False)
    for r, trace in enumerate(traces):
        keys = sorted(trace.samples)
        pick = [keys[int(round(k))] for k in np.linspace(0, len(keys) - 1, cols)] if keys else []
        rows = {row.frame: row for row in trace.rows}
        for c in range(cols):
            ax = axes[r][c]
            ax.set_xticks([])
            ax.set_yticks([])
            if c >= len(pick):
                ax.axis("off")
                continue
            idx = pick[c]
            ax.imshow(trace.samples[idx], cmap="gray", vmin=0, vmax=255)
            row = rows.get(idx)
            if row is not None:
                ax.set_title(f"#{idx} {row.exposure_us / 1e3:.1f}ms {row.gain_db:.0f}dB",
                             fontsize=7)
            if c == 0:
                ax.set_ylabel(trace.controller, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _heatmap(ax, landscape, grid, title, optimum=None, points=None):
    ex = np.asarray(landscape.exposure_us) / 1e3
    ga = np.asarray(landscape.gain_db)
    def edges(a):
        if a.size == 1:
            return np.array([a[0] - 0.5, a[0] + 0.5])
        mid = (a[1:] + a[:-1]) / 2
        return np.concatenate([[2 * a[0] - mid[0]], mid, [2 * a[-1] - mid[-1]]])
    mesh = ax.pcolormesh(edges(ex), edges(ga), grid, cmap="viridis", shading="flat")
    if points is not None and len(points):
        ax.plot(points[:, 0] / 1e3, points[:, 1], "w.", ms=5)
        ax.plot(points[:, 0] / 1e3, points[:, 1], "w-", lw=0.5, alpha=0.6)
    if optimum is not None:
        ax.plot(optimum.exposure_us / 1e3, optimum.gain_db, "o", color="red", ms=7,
                mec="white")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("exposure [ms]")
    ax.set_ylabel("gain [dB]")
    return mesh


def plot_landscapes(landscapes, path, *, metrics=("ewg", "newg")) -> None:
    """The paper's figure 5: one row per metric (EWG top, NEWG bottom), one column per
    landscape (e.g. lux level), each a heatmap over exposure x gain with its optimum (red).

    Parameters
    ----------
    landscapes : sequence of Landscape
        :func:`gcac.evaluate.sweep.sweep` results, one per column.
    path : str or Path
        Output image (PNG).
    metrics : sequence of str
        Metrics to show, one row each, in order.
    """
    plt = _pyplot()
    landscapes = list(landscapes)
    if not landscapes:
        raise ValueError("no landscapes to plot")
    rows, cols = len(metrics), len(landscapes)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols + 0.4, 2.6 * rows + 0.3),
                             squeeze=False)
    for c, land in enumerate(landscapes):
        head = f"{land.source} {land.lux:g} lux" if land.lux is not None else land.source
        for r, name in enumerate(metrics):
            opt = land.optimum(name)
            mesh = _heatmap(axes[r][c], land, land.values[name],
                            f"{head}\n{name}: {opt.exposure_us / 1e3:.1f} ms, "
                            f"{opt.gain_db:.0f} dB", opt)
            fig.colorbar(mesh, ax=axes[r][c], fraction=0.046, pad=0.03)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_gp_estimate(landscape, estimate, path, *, metric: str = "newg") -> None:
    """The paper's figure 3: the true landscape of ``metric`` beside the GP posterior mean
    (the optimizer's estimate) with its query points (white) and both optima (red).

    Parameters
    ----------
    landscape : Landscape
    estimate : GPEstimate
        :func:`gcac.evaluate.sweep.gp_estimate` of ``landscape`` and ``metric``.
    path : str or Path
        Output image (PNG).
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    truth = landscape.objective(metric)
    lo, hi = float(np.nanmin(truth)), float(np.nanmax(truth))
    t = estimate.truth
    m1 = _heatmap(axes[0], landscape, truth, f"true {metric}: {t.exposure_us / 1e3:.1f} ms, "
                  f"{t.gain_db:.0f} dB", t)
    d = estimate.optimum
    m2 = _heatmap(axes[1], landscape, estimate.mean,
                  f"GP mean, {estimate.n_evaluations} evaluations: "
                  f"{d.exposure_us / 1e3:.1f} ms, {d.gain_db:.0f} dB", d, estimate.points)
    m1.set_clim(lo, hi)
    m2.set_clim(lo, hi)
    fig.colorbar(m2, ax=list(axes), fraction=0.03, pad=0.02)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
