"""Draw a sweep's figures (called by `dlvins bench plot`; the C++ side computes every number).

Usage: plot_sweep.py DESCRIPTION.json OUT_DIR FORMATS   (FORMATS: comma-separated, e.g. png,pdf)
Figures: ate_stereo_vs_mono, ate_lg_vs_lk (when an extractor has both trackers), runtime_stages,
ablation_<axis> (one per axis of the sweep), trajectories_<sequence>. Failed cells are drawn as x.
"""
import json
import math
import os
import re
import sys
from statistics import median

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = [("extract", "extraction"), ("track", "tracking / matching"), ("estimator", "estimator"), ("loop", "loop")]


def save(fig, out_dir, name, formats, written):
    for fmt in formats:
        path = os.path.join(out_dir, f"{name}.{fmt}")
        fig.savefig(path, dpi=150, bbox_inches="tight")
        written.append(path)
    plt.close(fig)


def med_over_sequences(cells, scale):
    """Median over sequences of the cells' mean ATE; None when every one failed."""
    values = [c["ate_mean"] * scale for c in cells if not c["failed"] and c["ate_mean"] is not None]
    return median(values) if values else None


def ordered(values):
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def bars(ax, groups, series, value, unit):
    """Grouped bars: one group per entry of `groups`, one bar per series; None is drawn as x."""
    width = 0.8 / max(1, len(series))
    for k, s in enumerate(series):
        xs = [i + (k - (len(series) - 1) / 2) * width for i in range(len(groups))]
        ys = [value(g, s) for g in groups]
        ax.bar([x for x, y in zip(xs, ys) if y is not None], [y for y in ys if y is not None], width, label=s)
        for x, y in zip(xs, ys):
            if y is None:
                ax.plot(x, 0, marker="x", color="red", markersize=9, mew=2)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels(groups, rotation=30, ha="right")
    ax.set_ylabel(f"ATE RMSE [{unit}] (median over sequences)")
    ax.legend()
    ax.grid(axis="y", alpha=0.3)


def main(description, out_dir, formats):
    with open(description) as f:
        d = json.load(f)
    os.makedirs(out_dir, exist_ok=True)
    scale, unit, cells = d["scale"], d["unit"], d["cells"]
    written = []
    configs = ordered(c["configuration"] for c in cells)
    modes = sorted(ordered(c["mode"] for c in cells), key=lambda m: {"stereo": 0, "mono": 1}.get(m, 2))

    def cell_set(config=None, mode=None, base=None, axes=None):
        return [c for c in cells if (config is None or c["configuration"] == config) and (mode is None or c["mode"] == mode)
                and (base is None or c["base"] == base) and (axes is None or c["axes"] == axes)]

    # ATE, stereo vs mono.
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(configs) + 2), 4))
    bars(ax, configs, modes, lambda g, s: med_over_sequences(cell_set(config=g, mode=s), scale), unit)
    ax.set_title("ATE, stereo vs mono (x = failed on every sequence)")
    save(fig, out_dir, "ate_stereo_vs_mono", formats, written)

    # LightGlue vs Lucas-Kanade, per extractor that has both.
    extractors = ordered(c["frontend"].rsplit("_", 1)[0] for c in cells)
    both = [e for e in extractors if {e + "_lk", e + "_lg"} <= {c["frontend"] for c in cells}]
    if both:
        fig, axs = plt.subplots(1, len(modes), figsize=(5 * len(modes), 4), squeeze=False)
        for ax, mode in zip(axs[0], modes):
            bars(ax, both, ["lk", "lg"],
                 lambda g, s: med_over_sequences([c for c in cell_set(mode=mode) if c["frontend"] == f"{g}_{s}"], scale),
                 unit)
            ax.set_title(f"LK vs LightGlue, {mode}")
        save(fig, out_dir, "ate_lg_vs_lk", formats, written)

    # Runtime per stage, stacked.
    labels, stacks = [], {k: [] for k, _ in STAGES}
    for mode in modes:
        for config in configs:
            cs = cell_set(config=config, mode=mode)
            if not cs:
                continue
            labels.append(f"{config}\n{mode}")
            for k, _ in STAGES:
                vals = [c["stages"].get(k) for c in cs if c["stages"].get(k) is not None]
                stacks[k].append(sum(vals) / len(vals) if vals else 0.0)
    if labels:
        fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(labels) + 2), 4))
        bottom = [0.0] * len(labels)
        for k, name in STAGES:
            if any(stacks[k]):
                ax.bar(range(len(labels)), stacks[k], 0.7, bottom=bottom, label=name)
                bottom = [b + v for b, v in zip(bottom, stacks[k])]
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("ms per frame (mean)")
        ax.set_title("Runtime per stage")
        ax.legend()
        ax.grid(axis="y", alpha=0.3)
        save(fig, out_dir, "runtime_stages", formats, written)

    # Ablation curves, one figure per axis (others held at each of their values: one line each).
    keys = ordered(k for c in cells for k in c["axes"])
    for key in keys:
        fig, ax = plt.subplots(figsize=(6, 4))
        others = ordered(json.dumps({k: v for k, v in c["axes"].items() if k != key}, sort_keys=True)
                         for c in cells if key in c["axes"])
        numeric_all = []
        for base in ordered(c["base"] for c in cells if key in c["axes"]):
            for mode in modes:
                for other in others:
                    pts, flat = [], []
                    for v in ordered(c["axes"][key] for c in cells if key in c["axes"]):
                        cs = [c for c in cell_set(mode=mode, base=base) if c["axes"].get(key) == v
                              and json.dumps({k: x for k, x in c["axes"].items() if k != key}, sort_keys=True) == other]
                        if not cs:
                            continue
                        y = med_over_sequences(cs, scale)
                        try:
                            pts.append((float(v), y))
                        except ValueError:
                            flat.append((v, y))  # e.g. an "online" gain: a horizontal line
                    label = f"{base} {mode}" + ("" if other == "{}" else f" {other}")
                    pts.sort(key=lambda p: p[0])
                    numeric_all += [x for x, _ in pts]
                    if pts:
                        line, = ax.plot([x for x, y in pts if y is not None], [y for x, y in pts if y is not None],
                                        marker="o", label=label)
                        for x, y in pts:
                            if y is None:
                                ax.plot(x, 0, marker="x", color="red", markersize=9, mew=2)
                        for name, y in flat:
                            if y is not None:
                                ax.axhline(y, linestyle="--", color=line.get_color(), label=f"{label} ({name})")
        positive = [x for x in numeric_all if x > 0]
        if positive and len(positive) == len(numeric_all) and max(positive) / min(positive) >= 20:
            ax.set_xscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel(f"ATE RMSE [{unit}] (median over sequences)")
        ax.set_title(f"Ablation: {key}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        save(fig, out_dir, "ablation_" + re.sub(r"[^A-Za-z0-9_.-]", "_", key), formats, written)

    # Trajectory grids against ground truth, one figure per sequence.
    trajectories = d.get("trajectories", [])
    for seq in ordered(t["dataset"] for t in trajectories):
        ts = [t for t in trajectories if t["dataset"] == seq]
        cols = ordered(t["configuration"] for t in ts)
        rows = [m for m in modes if any(t["mode"] == m for t in ts)]
        fig, axs = plt.subplots(len(rows), len(cols), figsize=(3.2 * len(cols), 3.0 * len(rows)), squeeze=False)
        for i, mode in enumerate(rows):
            for j, config in enumerate(cols):
                ax = axs[i][j]
                t = next((t for t in ts if t["mode"] == mode and t["configuration"] == config), None)
                ax.set_aspect("equal", adjustable="datalim")
                ax.tick_params(labelsize=6)
                if t is None:
                    ax.set_axis_off()
                    continue
                g = list(zip(*t["gt_xy"]))
                e = list(zip(*t["est_xy"]))
                ax.plot(g[0], g[1], color="0.4", linewidth=1.0, label="ground truth")
                ax.plot(e[0], e[1], color="red" if t["failed"] else "tab:blue", linewidth=1.0, label="estimate")
                ax.set_title(f"{config} ({mode})\nATE {t['rmse'] * scale:.{1 if unit == 'mm' else 3}f} {unit}"
                             + (" x" if t["failed"] else ""), fontsize=7)
        axs[0][0].legend(fontsize=6)
        fig.suptitle(f"{seq}: aligned trajectories (x-y, metres)", fontsize=9)
        save(fig, out_dir, "trajectories_" + re.sub(r"[^A-Za-z0-9_.-]", "_", seq), formats, written)
    for path in written:
        print(path)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], [f for f in sys.argv[3].split(",") if f])
