#!/usr/bin/env python3
"""The paper's figures from a recorded run, as PNG files.

Fig. 9 (any run): TCP position (desired dashed, measured solid), the sensed external force with the
running contact motion's thresholds (dotted, where a motion tests an axis of R), and the stiffness, along
x, y and z of R over sim time, the FSM states shaded with the paper's colours (pick light red, move to
start light green, place light blue).

Fig. 11 (a reorganizing run, ``--fig11``): for each iteration, the plan Alg. 2 made while picking from
the box: the camera image (zoomed on the box) with the detected items (green: already reorganized,
orange: not yet) and the plan (goal green, start red), the occupancy grid OG, and OG* with the plan on it
(goal green, start red dashed, u yellow); the grids with B's y up, as the camera sees a box at yaw 0.

    cobot-fill run scenes/collaborative.toml --rrd run.rrd
    python tools/plot_run.py run.rrd -o docs/collaborative_traces.png
    cobot-fill run scenes/reorganize.toml --rrd reorganize.rrd
    python tools/plot_run.py reorganize.rrd --fig11 -o docs/reorganize_grids.png

Reads the recording back with rerun's own reader (``cobot_fill.viz``). Needs matplotlib:
``pip install ".[plot]"``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cobot_fill.viz import PHASE_COLORS, read_images, read_rows, read_series, read_states, state_intervals  # noqa: E402

AXES = ("x", "y", "z")
COLORS = ("tab:red", "tab:green", "tab:blue")
#: The states shaded in Fig. 9 and their legend labels.
SHADED = {"pick_from_conveyor": "pick", "pick_from_box": "pick", "move_to_start_pose": "move to start pose",
          "place": "place"}


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as error:  # pragma: no cover - the optional extra
        raise SystemExit("plot_run.py needs matplotlib: pip install '.[plot]'") from error
    return plt


def shade_states(axes, intervals, t_range=None) -> dict[str, int]:
    """Shade each stretch of a Fig. 9 state on every axis; returns how many stretches of each state."""
    counts: dict[str, int] = {}
    for start, end, state in intervals:
        if state not in SHADED:
            continue
        if t_range is not None and (end < t_range[0] or start > t_range[1]):
            continue
        color = np.array(PHASE_COLORS[state][:3]) / 255.0
        for ax in axes:
            ax.axvspan(start, end, color=color, alpha=0.55, lw=0, zorder=0)
        counts[state] = counts.get(state, 0) + 1
    return counts


def plot(series: dict, states: list[tuple[float, str]], out: Path, *, title: str = "",
         t_range: tuple[float, float] | None = None) -> dict:
    plt = _pyplot()
    from matplotlib.patches import Patch

    needed = ("plots/position/desired", "plots/position/measured", "plots/force", "plots/stiffness")
    missing = [name for name in needed if name not in series]
    if missing:
        raise SystemExit(f"the recording has no {', '.join(missing)}")
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    t_des, desired = series["plots/position/desired"]
    t_mea, measured = series["plots/position/measured"]
    t_f, force = series["plots/force"]
    t_k, stiffness = series["plots/stiffness"]
    thresholds = series.get("plots/force/threshold")
    t_end = float(max(t_des[-1], t_f[-1])) if len(t_des) else 0.0
    shaded = shade_states(axes, state_intervals(states, t_end), t_range)
    if t_range is not None:
        for ax in axes:
            ax.set_xlim(*t_range)
    drawn_thresholds = 0
    for i, (axis, color) in enumerate(zip(AXES, COLORS, strict=True)):
        axes[0].plot(t_des, desired[:, i], color=color, lw=1.0, ls="--", label=f"{axis} desired")
        axes[0].plot(t_mea, measured[:, i], color=color, lw=1.0, label=f"{axis} measured")
        axes[1].plot(t_f, force[:, i], color=color, lw=0.8, label=f"F{axis}")
        if thresholds is not None:
            axes[1].plot(thresholds[0], thresholds[1][:, i], color=color, lw=1.2, ls=":",
                         label=f"F{axis} threshold")
            drawn_thresholds += int(np.isfinite(thresholds[1][:, i]).sum())
        axes[2].plot(t_k, stiffness[:, i], color=color, lw=1.0, label=f"K{axis}")
    axes[0].set_ylabel("TCP position in R [m]")
    axes[1].set_ylabel("external force [N]")
    axes[2].set_ylabel("stiffness [N/m]")
    axes[2].set_xlabel("sim time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=9, fontsize=6)
    phases = [Patch(color=np.array(PHASE_COLORS[s][:3]) / 255.0, label=label)
              for s, label in (("pick_from_conveyor", "pick"), ("move_to_start_pose", "move to start pose"),
                               ("place", "place"))]
    fig.legend(handles=phases, loc="upper left", ncol=3, fontsize=8, frameon=False)
    if title:
        axes[0].set_title(title)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return {"png": str(out), "rows": {name: int(len(series[name][0])) for name in needed}, "t_end_s": t_end,
            "shaded": shaded, "threshold_points": drawn_thresholds}


def _overlay(path: Path, root: str) -> dict[float, tuple]:
    """time -> (goal's top-left (col, row), start's top-left (col, row), side in cells) of the plans drawn
    on a grid (rerun keeps boxes as centres and half sizes)."""
    goals = dict(read_rows(path, f"{root}/goal", "Boxes2D:centers"))
    starts = dict(read_rows(path, f"{root}/start", "Boxes2D:centers"))
    halves = dict(read_rows(path, f"{root}/goal", "Boxes2D:half_sizes"))
    out = {}
    for t in goals.keys() & starts.keys() & halves.keys():
        half = halves[t][0][0]
        out[t] = (np.array(goals[t][0]) - half, np.array(starts[t][0]) - half, 2 * half)
    return out


def plot_fig11(path: Path, out: Path, *, max_columns: int = 6) -> dict:
    """Fig. 11's panels from a reorganizing run's recording (see the module docstring)."""
    plt = _pyplot()
    from matplotlib.patches import Rectangle

    og, og_star = read_images(path, "grid/occupancy"), read_images(path, "grid_star/occupancy")
    if not og_star:
        raise SystemExit(f"{path} has no OG* (grid_star/occupancy): record a reorganizing run (task.mode)")
    frames = read_images(path, "camera/rgb")
    items = read_rows(path, "camera/items", "Points2D:positions")
    item_colors = dict(read_rows(path, "camera/items", "Points2D:colors"))
    plans = _overlay(path, "grid_star")
    camera_goal = dict(read_rows(path, "camera/plan/goal", "LineStrips2D:strips"))
    camera_start = dict(read_rows(path, "camera/plan/start", "LineStrips2D:strips"))
    og_at = dict(og)
    # One column per iteration: the plans made while picking from the box (which item Alg. 2 moves next,
    # all items still in the box), as the paper's Fig. 11 shows them.
    states = read_states(path)
    picking = [(a, b) for a, b, state in state_intervals(states, float("inf")) if state == "pick_from_box"]
    columns = [(t, grid) for t, grid in og_star if t in plans and any(a <= t < b for a, b in picking)]
    columns = (columns or [(t, grid) for t, grid in og_star if t in plans] or og_star)[:max_columns]
    fig, axes = plt.subplots(3, len(columns), figsize=(3.2 * len(columns), 7.5), squeeze=False)
    for k, (t, star) in enumerate(columns):
        frame = next((f for ft, f in reversed(frames) if ft <= t), frames[0][1] if frames else None)
        ax = axes[0, k]
        if frame is not None:
            ax.imshow(frame)
        marks = [np.array(p) for it, positions in items if it == t for p in positions]
        marks += [np.array(p) for strips in (camera_goal.get(t), camera_start.get(t)) if strips for p in strips[0]]
        if marks and frame is not None:  # zoom on the box: the items and the plan, with a margin
            low, high = np.min(marks, axis=0) - 45, np.max(marks, axis=0) + 45
            ax.set_xlim(max(low[0], 0), min(high[0], frame.shape[1]))
            ax.set_ylim(min(high[1], frame.shape[0]), max(low[1], 0))
        for it, positions in items:
            if it == t:
                colors = [((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255) for c in item_colors.get(t, [])]
                for p, c in zip(positions, colors or [(255, 140, 0)] * len(positions), strict=False):
                    ax.plot(*p, "o", ms=9, mfc="none", mec=np.array(c) / 255.0, mew=2)
        for strips, color in ((camera_goal.get(t), "lime"), (camera_start.get(t), "red")):
            if strips:
                strip = np.array(strips[0])
                ax.plot(strip[:, 0], strip[:, 1], color=color, lw=1.2)
        ax.set_title(f"t = {t:.0f} s", fontsize=9)
        for row, grid in ((1, og_at.get(t)), (2, star)):
            ax = axes[row, k]
            if grid is not None:
                ax.imshow(grid, cmap="gray", vmin=0, vmax=255, origin="lower")  # B's y up, as in the image
            if row == 2 and t in plans:
                goal, start, size = plans[t]
                ax.add_patch(Rectangle((goal[0] - 0.5, goal[1] - 0.5), size, size, fill=False, ec="lime", lw=1.5))
                ax.add_patch(Rectangle((start[0] - 0.5, start[1] - 0.5), size, size, fill=False, ec="red", lw=1.2,
                                       ls="--"))
                ax.annotate("", xy=(goal[0] - 0.5 + size / 2, goal[1] - 0.5 + size / 2),
                            xytext=(start[0] - 0.5 + size / 2, start[1] - 0.5 + size / 2),
                            arrowprops={"arrowstyle": "->", "color": "yellow"})
        for row in range(3):
            axes[row, k].set_xticks([])
            axes[row, k].set_yticks([])
    for row, label in enumerate(("camera: items (green: reorganized)", "OG", "OG* (Alg. 2)")):
        axes[row, 0].set_ylabel(label, fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return {"png": str(out), "columns": len(columns), "plans": len(plans), "og": len(og), "og_star": len(og_star)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", help="an .rrd file written by cobot-fill run --rrd")
    parser.add_argument("-o", "--out", default=None, help="PNG to write (default: next to the recording)")
    parser.add_argument("--fig11", action="store_true", help="Fig. 11's grids (a reorganizing run)")
    parser.add_argument("--title", default="", help="title of the figure")
    parser.add_argument("--from-s", type=float, default=None, help="start of the time range [s]")
    parser.add_argument("--to-s", type=float, default=None, help="end of the time range [s]")
    parser.add_argument("--json", action="store_true", help="print what was plotted as JSON")
    args = parser.parse_args(argv)
    path = Path(args.recording)
    if not path.is_file():
        parser.error(f"{path}: no such recording")
    out = Path(args.out) if args.out else path.with_suffix(".fig11.png" if args.fig11 else ".png")
    if args.fig11:
        result = plot_fig11(path, out)
        print(json.dumps(result) if args.json else f"wrote {result['png']} ({result['columns']} plans)")
        return 0
    series = read_series(path)
    t_range = None
    if args.from_s is not None or args.to_s is not None:
        t_end = max(float(np.max(t)) for t, _ in series.values()) if series else 0.0
        t_range = (args.from_s or 0.0, args.to_s if args.to_s is not None else t_end)
    result = plot(series, read_states(path), out, title=args.title, t_range=t_range)
    print(json.dumps(result) if args.json else f"wrote {result['png']} ({result['rows']['plots/force']} rows, "
                                                    f"{result['t_end_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
