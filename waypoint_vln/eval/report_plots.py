"""The report's plots (matplotlib Agg, PNG): each takes {run name: records} and draws the runs side
by side (grouped bars) or overlaid (lines, histograms, scatter), so one run's report and a
comparison of several use the same figures. Each `plot_*` returns the figure's caption (what
every number means, as docs/report.md) or None when no run has the data it needs.

- SR and SPL by path-length bin: episodes binned by their geodesic start-to-goal distance
  (`LENGTH_BINS_M`), mean success and SPL in % per bin; n = episodes in the bin.
- NE histogram: navigation error (m) in 1 m bins, % of the run's episodes, the success radius dashed.
- Speed histogram: TL / EET in cm/s in the paper's bins (`SPEED_BINS_CM_S`, 5.0-6.5 ... 11.0-12.5,
  plus below and above), % of episodes with EET > 0.
- Waypoint distance by episode phase: mean predicted distance r (m) of the waypoints in each
  quarter of an episode (waypoint k of K in quarter floor(4k / K)), +- one standard deviation.
- EET vs T: each episode's EET against its RRT* minimal time T (s); the diagonal is EET = T.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from waypoint_vln.eval.report_data import phase_distances, speeds_cm_per_s
from waypoint_vln.task import SUCCESS_DISTANCE

LENGTH_BINS_M = (0.0, 6.0, 8.0, 10.0, 12.0, 14.0, math.inf)
SPEED_BINS_CM_S = (-math.inf, 5.0, 6.5, 8.0, 9.5, 11.0, 12.5, math.inf)
NE_BIN_M = 1.0
NE_MAX_M = 20.0
"""NE histogram: 1 m bins up to 20 m; larger errors fall in the last bin."""
PHASES = 4
FIGSIZE = (6.0, 3.4)
DPI = 90

Runs = dict[str, list[dict]]


def _bin_labels(edges) -> list[str]:
    """'< 5', '5-6.5', ..., '>= 12.5' for bin edges (open ends at +-inf; a 0 lower end reads '< hi')."""
    labels = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if lo in (-math.inf, 0.0):
            labels.append(f"< {hi:g}")
        elif hi == math.inf:
            labels.append(f">= {lo:g}")
        else:
            labels.append(f"{lo:g}-{hi:g}")
    return labels


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    _figure().close(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buffer.getvalue())


def _finish(fig, ax, path: Path, xlabel: str, ylabel: str, title: str) -> None:
    """Label a one-panel figure (axes, title, legend) and save it as PNG at `path`."""
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    _save(fig, path)


def _grouped_bars(ax, labels, values_by_run: dict[str, list[float]], counts_by_run: dict[str, list[int]] | None = None) -> None:
    names = list(values_by_run)
    width = 0.8 / max(len(names), 1)
    x = np.arange(len(labels))
    for i, name in enumerate(names):
        bars = ax.bar(x + (i - (len(names) - 1) / 2) * width, values_by_run[name], width, label=name)
        if counts_by_run is not None and len(names) <= 3:
            for bar, n in zip(bars, counts_by_run[name], strict=True):
                ax.annotate(f"{n}", (bar.get_x() + bar.get_width() / 2, bar.get_height()), ha="center", va="bottom", fontsize=6)
    ax.set_xticks(x, labels, fontsize=7)


def plot_sr_spl_by_length(runs: Runs, path: Path) -> str | None:
    edges = LENGTH_BINS_M
    labels = _bin_labels(edges)
    usable = {n: [r for r in rs if r.get("geodesic_distance") and r["metrics"].get("success") is not None] for n, rs in runs.items()}
    if not any(usable.values()):
        return None
    plt = _figure()
    fig, axes = plt.subplots(1, 2, figsize=(FIGSIZE[0] * 1.6, FIGSIZE[1]), sharey=True)
    for ax, key, title in ((axes[0], "success", "SR"), (axes[1], "spl", "SPL")):
        values, counts = {}, {}
        for name, records in usable.items():
            d = np.array([r["geodesic_distance"] for r in records])
            v = np.array([r["metrics"][key] or 0.0 for r in records])
            which = np.digitize(d, edges[1:-1])
            values[name] = [100 * float(v[which == b].mean()) if np.any(which == b) else 0.0 for b in range(len(labels))]
            counts[name] = [int(np.count_nonzero(which == b)) for b in range(len(labels))]
        _grouped_bars(ax, labels, values, counts)
        ax.set_title(f"{title} by path length", fontsize=9)
        ax.set_xlabel("geodesic start-goal distance (m)", fontsize=8)
        ax.set_ylim(0, 105)
    axes[0].set_ylabel("%", fontsize=8)
    axes[1].legend(fontsize=7)
    _save(fig, path)
    return ("Success rate (left) and SPL (right), in %, of the episodes in each bin of geodesic start-to-goal "
            "distance (m); the number above a bar is the bin's episode count.")


def plot_ne_histogram(runs: Runs, path: Path, success_distance: float = SUCCESS_DISTANCE) -> str | None:
    errors = {n: np.array([r["metrics"]["distance_to_goal"] for r in rs if r["metrics"].get("distance_to_goal") is not None])
              for n, rs in runs.items()}
    if not any(len(e) for e in errors.values()):
        return None
    fig, ax = _figure().subplots(figsize=FIGSIZE)
    edges = np.arange(0.0, NE_MAX_M + NE_BIN_M, NE_BIN_M)
    for name, e in errors.items():
        if len(e):
            ax.hist(np.minimum(e, NE_MAX_M - 1e-6), bins=edges, weights=np.full(len(e), 100.0 / len(e)),
                    histtype="step", linewidth=1.8, label=name)
    ax.axvline(success_distance, color="#d62728", linestyle="--", linewidth=1, label=f"success radius {success_distance:g} m")
    _finish(fig, ax, path, f"navigation error NE (m; last bin: >= {NE_MAX_M - NE_BIN_M:g})", "% of episodes", "NE histogram")
    return (f"Navigation error NE (geodesic distance from the final position to the goal, m) in {NE_BIN_M:g} m bins, "
            f"in % of the run's episodes; errors of {NE_MAX_M - NE_BIN_M:g} m or more fall in the last bin. The dashed "
            "line is the success radius.")


def plot_speed_histogram(runs: Runs, path: Path) -> str | None:
    speeds = {n: np.array(speeds_cm_per_s(rs)) for n, rs in runs.items()}
    if not any(len(s) for s in speeds.values()):
        return None
    edges = SPEED_BINS_CM_S
    labels = _bin_labels(edges)
    values = {}
    for name, s in speeds.items():
        which = np.digitize(s, edges[1:-1])
        values[name] = [100.0 * np.count_nonzero(which == b) / max(len(s), 1) for b in range(len(labels))]
    fig, ax = _figure().subplots(figsize=FIGSIZE)
    _grouped_bars(ax, labels, values)
    _finish(fig, ax, path, "execution speed TL / EET (cm/s)", "% of episodes", "Execution speed")
    return ("Execution speed TL / EET (trajectory length over estimated execution time, cm/s) in the paper's bins "
            "(5.0-6.5 ... 11.0-12.5 cm/s, plus below 5.0 and from 12.5), in % of the episodes with EET > 0.")


def plot_waypoint_distance_by_phase(runs: Runs, path: Path) -> str | None:
    phases = {n: phase_distances(rs, PHASES) for n, rs in runs.items()}
    if not any(any(p) for p in phases.values()):
        return None
    fig, ax = _figure().subplots(figsize=FIGSIZE)
    x = np.arange(1, PHASES + 1)
    for name, groups in phases.items():
        if not any(groups):
            continue
        mean = [float(np.mean(g)) if g else np.nan for g in groups]
        sd = [float(np.std(g)) if g else np.nan for g in groups]
        ax.errorbar(x, mean, yerr=sd, marker="o", capsize=3, label=name)
    ax.set_xticks(x, [f"Q{i}" for i in x])
    _finish(fig, ax, path, "episode phase (quarter of the episode's waypoints)", "waypoint distance r (m)", "Waypoint distance by episode phase")
    return ("Mean predicted waypoint distance r (m) in each quarter of an episode (waypoint k of K, counted from 0, "
            "falls in quarter floor(4k / K) + 1); bars: +- one standard deviation.")


def plot_eet_vs_t(runs: Runs, path: Path) -> str | None:
    pairs = {n: np.array([(r["metrics"]["minimal_time"], r["metrics"]["eet"]) for r in rs
                          if r["metrics"].get("minimal_time") is not None and r["metrics"].get("eet") is not None]).reshape(-1, 2)
             for n, rs in runs.items()}
    if not any(len(p) for p in pairs.values()):
        return None
    fig, ax = _figure().subplots(figsize=(FIGSIZE[1] * 1.3, FIGSIZE[1] * 1.3))
    right = max(float(p[:, 0].max()) for p in pairs.values() if len(p)) * 1.1
    top = max(float(p[:, 1].max()) for p in pairs.values() if len(p)) * 1.05
    ax.plot([0, min(right, top)], [0, min(right, top)], color="grey", linewidth=1, linestyle="--", label="EET = T")
    for name, p in pairs.items():
        if len(p):
            ax.scatter(p[:, 0], p[:, 1], s=10, alpha=0.7, label=name)
    ax.set_xlim(0, right)
    ax.set_ylim(0, max(top, right))
    _finish(fig, ax, path, "T, RRT* minimal time (s)", "EET (s)", "EET vs T")
    return ("Each episode's estimated execution time EET against the minimal time T found by RRT* under the same "
            "motion model (s); points above the diagonal took longer than the fastest plan.")


PLOTS: tuple[tuple[str, str, Callable], ...] = (
    ("sr_spl_by_length.png", "SR and SPL by path length", plot_sr_spl_by_length),
    ("ne_histogram.png", "NE histogram", plot_ne_histogram),
    ("speed_histogram.png", "Execution speed (TL / EET)", plot_speed_histogram),
    ("waypoint_distance_by_phase.png", "Waypoint distance by episode phase", plot_waypoint_distance_by_phase),
    ("eet_vs_t.png", "EET vs T", plot_eet_vs_t),
)
"""(file name, title, plot function) of every plot, in page order."""


def write_plots(runs: Runs, out_dir: Path, success_distance: float = SUCCESS_DISTANCE) -> list[dict]:
    """Draw every plot that has data into `out_dir`; returns [{file, title, caption}] (file names
    relative to `out_dir`)."""
    shown = []
    for name, title, plot in PLOTS:
        kwargs = {"success_distance": success_distance} if plot is plot_ne_histogram else {}
        caption = plot(runs, out_dir / name, **kwargs)
        if caption is not None:
            shown.append({"file": name, "title": title, "caption": caption})
    return shown
