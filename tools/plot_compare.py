#!/usr/bin/env python3
"""Plots of `drape compare`, from the run directories it lists in its manifest (plots.json).

usage: plot_compare.py MANIFEST.json

Every plot is exactly plot_size pixels. Exit status 3, silently, when matplotlib is missing: drape
then tries the system python3 and otherwise reports the plots as skipped; any other failure is an error.
"""
import csv
import json
import math
import sys

try:
    import matplotlib

    matplotlib.use("Agg")  # headless
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(3)

DPI = 100
COLOURS = ["#c0392b", "#2471a3", "#229954", "#7d3c98", "#b9770e"]


def read_csv(run_dir):
    """metrics.csv as columns of floats; empty cells (no downhill direction) become None."""
    with open(f"{run_dir}/metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) if r[key] != "" else None for r in rows] for key in rows[0]}


def read_summary(run_dir):
    with open(f"{run_dir}/summary.json") as f:
        return json.load(f)


def figure(size):
    return plt.subplots(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)


def save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)  # no bbox_inches: the size stays exactly plot_size
    plt.close(fig)


def time_series(scene, size, column, path, title, ylabel, log=False, window_only=False):
    fig, ax = figure(size)
    t0, t1 = scene["window"]
    for k, method in enumerate(scene["methods"]):
        data = read_csv(scene["runs"][method])
        pairs = [(t, v) for t, v in zip(data["t"], data[column]) if v is not None and (not window_only or t0 <= t <= t1)]
        if log:
            # Zero (exact rest) has no logarithm: drawn at the floor so it stays visible.
            pairs = [(t, max(v, 1e-12)) for t, v in pairs]
        ax.plot([p[0] for p in pairs], [p[1] for p in pairs], color=COLOURS[k % len(COLOURS)], lw=1.0, label=method)
    if log:
        ax.set_yscale("log")
    if not window_only:
        ax.axvspan(t0, t1, color="#999999", alpha=0.12, label="metrics window")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{scene['name']}: {title}")
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, path)


def downhill(scene, size, path):
    fig, ax = figure(size)
    expected = None
    for k, method in enumerate(scene["methods"]):
        data = read_csv(scene["runs"][method])
        ax.plot(data["t"], data["downhill"], color=COLOURS[k % len(COLOURS)], lw=1.2, label=method)
        expected = expected or read_summary(scene["runs"][method])["metrics"]["slide_accel_expected"]
    if expected is not None:
        ts = data["t"]
        ax.plot(ts, [0.5 * expected * t * t for t in ts], "k--", lw=1.0,
                label=f"g (sin θ − μ cos θ) t² / 2, {expected:.3f} m/s²")
    s0, s1 = scene["slide_window"]
    ax.axvspan(s0, s1, color="#999999", alpha=0.12, label="slide_accel fit window")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("downhill travel of the centroid (m)")
    ax.set_title(f"{scene['name']}: sliding")
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, path)


SWEEP_METRICS = ["jitter_rms", "max_penetration", "normal_std", "max_strain", "slide_accel_ratio", "ms_per_frame"]


def sweep(scene, size, path):
    info = scene["sweep"]
    labels = [v["value"] for v in info["values"]]
    try:
        xs = [float(v) for v in labels]
    except ValueError:
        xs = list(range(len(labels)))  # not numbers: evenly spaced, labelled
    metrics = [m for m in SWEEP_METRICS
               if any(read_summary(d)["metrics"].get(m) is not None for v in info["values"] for d in v["runs"].values())]
    cols = 3
    rows = math.ceil(len(metrics) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI, squeeze=False)
    for ax, metric in zip(axes.flat, metrics):
        for k, method in enumerate(scene["methods"]):
            ys = [read_summary(v["runs"][method])["metrics"].get(metric) for v in info["values"]]
            pts = [(x, y) for x, y in zip(xs, ys) if y is not None]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=3, color=COLOURS[k % len(COLOURS)], label=method)
        ax.set_title(metric, fontsize=9)
        ax.set_xticks(xs, labels, fontsize=8)
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"{scene['name']}: metrics against {info['key']}", fontsize=10)
    save(fig, path)


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(sys.argv[1]) as f:
        manifest = json.load(f)
    size = manifest["plot_size"]
    for scene in manifest["scenes"]:
        plots = scene["plots"]
        time_series(scene, size, "centre_y", plots["centre_y"], "centre_y (Fig. 5)", "centre_y (m)")
        time_series(scene, size, "mean_displacement", plots["mean_displacement"],
                    "mean displacement per substep (Fig. 7)", "mean |x(t_k) − x(t_k−1)| (m)", log=True)
        time_series(scene, size, "contact_normal_rms", plots["contact_normal"],
                    "normal displacement of contact vertices", "RMS of phi(t_k) − phi(t_k−1) (m)", window_only=True)
        if "downhill" in plots:
            downhill(scene, size, plots["downhill"])
        if "sweep" in scene:
            sweep(scene, size, scene["sweep"]["plot"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
