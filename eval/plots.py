"""Figure 5-style confidence curves, a Table 2 plot and a false-target timeline."""

from __future__ import annotations

from itertools import groupby
from pathlib import Path

import numpy as np

from eval.tables import seed_of

__all__ = ["write_plots"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    _plt().close(fig)
    return path


def confidence_curves(results, out: Path) -> Path | None:
    res = sorted((r for r in results if r["suite"] == "confidence" and r["policy"] == "dqn"), key=lambda r: r["id"])
    if not res:
        return None
    dets = [r["detector"] for r in res]
    det = "yolov8n-onnx" if "yolov8n-onnx" in dets else dets[0]  # the default in-the-loop detector
    res = [r for r in res if r["detector"] == det][:10]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for r in res:
        ax.plot(r["conf_trace"], lw=1.2, alpha=0.85, label=f"episode {r['episode']}")
    ax.axhline(0.9, color="k", ls="--", lw=0.8)
    ax.set_xlabel("step")
    ax.set_ylabel("max 'vehicle' confidence")
    ax.set_ylim(0, 1.02)
    ax.set_title(f"Confidence over the episode, {det} + dqn (cf. paper Figure 5)")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out / "fig5_confidence_curves.png")


def bar_policies(res) -> dict[str, list[str]]:
    """Table 2 plot's bars -> the policies each pools: ``dqn`` pools its seeds (``dqn``, ``dqn-seed1``, ...),
    as the tables' "dqn (N seeds)" rows do; each baseline is itself. Bars with no episode are left out."""
    members = {p: sorted({r["policy"] for r in res if (seed_of(r["policy"])[0] if p == "dqn" else r["policy"]) == p})
               for p in ("dqn", "oracle", "servo", "random", "static")}
    return {p: m for p, m in members.items() if m}


def false_target_sample(results, per_cell: int = 3) -> list[dict]:
    """The first ``per_cell`` ``dqn`` episodes of each decoy, in episode order: at paper scale all 30 a decoy
    would bury the curves."""
    res = sorted((r for r in results if r["suite"] == "false-target" and r["policy"] == "dqn" and "decoy_trace" in r),
                 key=lambda r: (r["cell"], r["episode"]))
    return [r for _, runs in groupby(res, key=lambda r: r["cell"]) for r in list(runs)[:per_cell]]


def table2_plot(results, out: Path) -> Path | None:
    suites = [s for s in ("distance", "speed") if any(r["suite"] == s for r in results)]
    if not suites:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(suites), figsize=(5.5 * len(suites), 4), dpi=110, squeeze=False)
    for ax, suite in zip(axes[0], suites):
        res = [r for r in results if r["suite"] == suite]
        cells = []
        for r in sorted(res, key=lambda r: r["id"]):
            if r["cell"] not in cells:
                cells.append(r["cell"])
        members = bar_policies(res)
        pols = list(members)
        width = 0.8 / max(len(pols), 1)
        for i, p in enumerate(pols):
            values = [[r["R_total"] for r in res if r["cell"] == c and r["policy"] in members[p]] or [np.nan] for c in cells]
            label = f"{p} ({len(members[p])} seeds)" if len(members[p]) > 1 else p
            ax.bar(np.arange(len(cells)) + i * width, [np.mean(v) for v in values], width,
                   yerr=[np.std(v) for v in values], label=label, capsize=2)
        ax.axhline(285, color="k", ls="--", lw=0.8, label="goal 285")
        ax.set_xticks(np.arange(len(cells)) + width * (len(pols) - 1) / 2, cells, rotation=20)
        ax.set_ylabel("R_total")
        ax.set_title(f"Table 2, {suite} scene")
        ax.legend(fontsize=7)
    return _save(fig, out / "table2_rewards.png")


def false_target_timeline(results, out: Path) -> Path | None:
    res = false_target_sample(results)
    if not res:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    ax2 = ax.twinx()
    for r in res:
        trace = [np.nan if d is None else d for d in r["decoy_trace"]]
        line, = ax.plot(trace, lw=1.3, label=f"{r['cell']} ep {r['episode']}: vehicle score on decoy")
        ax2.plot(r["zoom_trace"], lw=0.8, ls=":", color=line.get_color())
    ax.axhline(0.5, color="k", ls="--", lw=0.8)
    ax.set_xlabel("step")
    ax.set_ylabel("'vehicle' score on the decoy (solid)")
    ax2.set_ylabel("zoom (dotted)")
    ax.set_ylim(0, 1.02)
    ax.set_title("False-target timeline (cf. paper Figure 8)")
    ax.legend(fontsize=7)
    return _save(fig, out / "fig8_false_target_timeline.png")


def premise_figure(results, out: Path, suite: str = "premise") -> Path | None:
    """Held confidence (colour) and success (text) by lighting x weather: a row per policy, a column per detector."""
    res = [r for r in results if r["suite"] == suite and "conditions" in r]
    if not res:
        return None
    from scenes.spec import WEATHER_PRESETS

    lightings = ["day", "dusk", "night"]
    dets = sorted({r["detector"] for r in res})
    pols = [p for p in ("oracle", "servo", "static") if any(r["policy"] == p for r in res)]
    pols += sorted({r["policy"] for r in res} - set(pols))
    plt = _plt()
    fig, axes = plt.subplots(len(pols), len(dets), figsize=(3.9 * len(dets), 2.3 * len(pols) + 0.6), dpi=110, squeeze=False)
    for i, p in enumerate(pols):
        for j, det in enumerate(dets):
            ax = axes[i][j]
            grid = np.full((len(lightings), len(WEATHER_PRESETS)), np.nan)
            for a, light in enumerate(lightings):
                for b, weather in enumerate(WEATHER_PRESETS):
                    eps = [r for r in res if r["policy"] == p and r["detector"] == det
                           and r["conditions"]["lighting"] == light and r["conditions"]["weather"] == weather]
                    if eps:
                        grid[a, b] = np.median([r["final_conf"] for r in eps])
                        wins = sum(r["success"] for r in eps)
                        ax.text(b, a, f"{grid[a, b]:.2f}\n{wins}/{len(eps)}", ha="center", va="center", fontsize=7,
                                color="white" if grid[a, b] < 0.55 else "black")
            im = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
            ax.set_xticks(range(len(WEATHER_PRESETS)), WEATHER_PRESETS, fontsize=7)
            ax.set_yticks(range(len(lightings)), lightings, fontsize=7)
            ax.set_title(f"{det} + {p}", fontsize=9)
    fig.subplots_adjust(hspace=0.45)
    fig.colorbar(im, ax=axes, shrink=0.8, label="held confidence (median); text: median, successes/episodes")
    fig.suptitle("Premise: confidence once the camera steers, every route", fontsize=10)
    path = out / "premise.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")  # tight_layout cannot place a shared colour bar
    plt.close(fig)
    return path


def write_plots(results: list[dict], out: Path | str) -> list[Path]:
    out = Path(out)
    paths = [confidence_curves(results, out), table2_plot(results, out), false_target_timeline(results, out),
             premise_figure(results, out)]
    return [p for p in paths if p is not None]
