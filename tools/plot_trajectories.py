"""Plot aligned trajectories over ground truth (called by `dlvins plot`; the C++ side aligns).

Usage: plot_trajectories.py DESCRIPTION.json OUT.png
The description holds the ground truth positions and, per estimate, aligned positions, per-pose
errors and stamps, all computed by dlvins's evaluation (so the figure shows exactly what ATE measured).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402


def coloured_line(ax, xy, err, norm, cmap):
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    lc = LineCollection(segments, cmap=cmap, norm=norm, linewidths=1.8)
    lc.set_array(0.5 * (err[:-1] + err[1:]))
    ax.add_collection(lc)
    return lc


def main(description_path, out_path):
    with open(description_path) as f:
        d = json.load(f)
    gt = np.asarray(d["gt"]["xyz"], dtype=float).reshape(-1, 3)
    ests = d["estimates"]
    single = len(ests) == 1
    fig = plt.figure(figsize=(14, 9))
    grid = fig.add_gridspec(2, 2, height_ratios=[3, 2])
    views = [(fig.add_subplot(grid[0, 0]), (0, 1), "top view (x-y)"),
             (fig.add_subplot(grid[0, 1]), (0, 2), "side view (x-z)")]
    ax_err = fig.add_subplot(grid[1, :])
    cmap = plt.get_cmap("jet")
    all_err = np.concatenate([np.asarray(e["error"], dtype=float) for e in ests])
    norm = plt.Normalize(vmin=0.0, vmax=max(float(all_err.max()), 1e-9))
    colours = plt.get_cmap("tab10")
    t0 = min(float(e["t"][0]) for e in ests)
    for ax, (i, j), name in views:
        if len(gt):
            ax.plot(gt[:, i], gt[:, j], color="0.45", linestyle="--", linewidth=1.2, label="ground truth")
        for k, e in enumerate(ests):
            xyz = np.asarray(e["xyz"], dtype=float).reshape(-1, 3)
            err = np.asarray(e["error"], dtype=float)
            label = "{} (ATE {:.4f} m{})".format(e["label"], e["rmse"], ", FAILED" if e["failed"] else "")
            if single and len(xyz) > 1:
                lc = coloured_line(ax, xyz[:, [i, j]], err, norm, cmap)
                ax.plot([], [], color=cmap(0.5), label=label)
            else:
                ax.plot(xyz[:, i], xyz[:, j], color=colours(k % 10), linewidth=1.4, label=label)
        ax.set_title(name)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if single and len(ests[0]["xyz"]) > 1:
        fig.colorbar(lc, ax=[v[0] for v in views], shrink=0.8, label="position error [m]")
    for k, e in enumerate(ests):
        t = np.asarray(e["t"], dtype=float) - t0
        ax_err.plot(t, e["error"], color=colours(k % 10), linewidth=1.2, label=e["label"])
    ax_err.set_xlabel("frame index" if d.get("index_stamps") else "time [s]")
    ax_err.set_ylabel("position error [m]")
    ax_err.set_title("error over time (alignment: {})".format(d.get("align", "?")))
    ax_err.grid(True, alpha=0.3)
    ax_err.legend(loc="best", fontsize=8)
    fig.suptitle(d.get("title", ""))
    fig.savefig(out_path, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: plot_trajectories.py DESCRIPTION.json OUT.png")
    main(sys.argv[1], sys.argv[2])
