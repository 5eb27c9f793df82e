"""The paper's Fig. 9 traces of a recorded run as a PNG: TCP position (desired and measured), the sensed
external force and the stiffness, along x, y and z of R, over sim time, the FSM states shaded.

    cobot-fill run scenes/collaborative.toml --rrd run.rrd
    python tools/plot_run.py run.rrd -o docs/collaborative_traces.png

Reads the recording back with rerun's own reader (``cobot_fill.viz.read_series``). Needs matplotlib:
``pip install ".[plot]"``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cobot_fill.viz import read_series  # noqa: E402

AXES = ("x", "y", "z")
COLORS = ("tab:red", "tab:green", "tab:blue")


def plot(series: dict, out: Path, *, title: str = "", t_range: tuple[float, float] | None = None) -> dict:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as error:  # pragma: no cover - the optional extra
        raise SystemExit("plot_run.py needs matplotlib: pip install '.[plot]'") from error
    needed = ("plots/position/desired", "plots/position/measured", "plots/force", "plots/stiffness")
    missing = [name for name in needed if name not in series]
    if missing:
        raise SystemExit(f"the recording has no {', '.join(missing)}")
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    t_des, desired = series["plots/position/desired"]
    t_mea, measured = series["plots/position/measured"]
    t_f, force = series["plots/force"]
    t_k, stiffness = series["plots/stiffness"]
    if t_range is not None:
        for ax in axes:
            ax.set_xlim(*t_range)
    for i, (axis, color) in enumerate(zip(AXES, COLORS, strict=True)):
        axes[0].plot(t_des, desired[:, i], color=color, lw=1.0, ls="--", label=f"{axis} desired")
        axes[0].plot(t_mea, measured[:, i], color=color, lw=1.0, label=f"{axis} measured")
        axes[1].plot(t_f, force[:, i], color=color, lw=0.8, label=f"F{axis}")
        axes[2].plot(t_k, stiffness[:, i], color=color, lw=1.0, label=f"K{axis}")
    axes[0].set_ylabel("TCP position in R [m]")
    axes[1].set_ylabel("external force [N]")
    axes[2].set_ylabel("stiffness [N/m]")
    axes[2].set_xlabel("sim time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=6, fontsize=7)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return {"png": str(out), "rows": {name: int(len(series[name][0])) for name in needed},
            "t_end_s": float(t_des[-1]) if len(t_des) else 0.0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", help="an .rrd file written by cobot-fill run --rrd")
    parser.add_argument("-o", "--out", default=None, help="PNG to write (default: next to the recording)")
    parser.add_argument("--title", default="", help="title of the figure")
    parser.add_argument("--from-s", type=float, default=None, help="start of the time range [s]")
    parser.add_argument("--to-s", type=float, default=None, help="end of the time range [s]")
    parser.add_argument("--json", action="store_true", help="print what was plotted as JSON")
    args = parser.parse_args(argv)
    path = Path(args.recording)
    out = Path(args.out) if args.out else path.with_suffix(".png")
    series = read_series(path)
    t_range = None
    if args.from_s is not None or args.to_s is not None:
        t_end = max(float(np.max(t)) for t, _ in series.values()) if series else 0.0
        t_range = (args.from_s or 0.0, args.to_s if args.to_s is not None else t_end)
    result = plot(series, out, title=args.title, t_range=t_range)
    print(json.dumps(result) if args.json else f"wrote {result['png']} ({result['rows']['plots/force']} rows, "
                                                    f"{result['t_end_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
