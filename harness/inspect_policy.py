"""What a learned policy does at each state: greedy-action maps over the paper's 3-d state.

The DQN sees only ``[s_x, s_y, s_a]`` (``(0, 0, 0)`` when nothing is detected), so its
whole behaviour is a map from that box to an action. Two slices of it show where it
centres, zooms and stays: ``s_x`` against ``s_a`` (target on the horizontal line through
the image centre) and ``s_x`` against ``s_y`` (target at the expected size).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .env import ACTION_NAMES, observation_builder

__all__ = ["q_values", "greedy_actions", "plot_action_map"]


def q_values(model, states: np.ndarray) -> np.ndarray:
    """The Q-network's values, one row of 7 per row of ``states``.

    :param model: an SB3 DQN.
    :param states: rows of ``[s_x, s_y, s_a]``; for a policy trained on an extended observation
        (``PTZExtended-v0``, ``PTZSearch-v0``, ``PTZSeek-v0``, ...) they are extended as on the first
        step of an episode (widest zoom, no last action, not yet turned, not yet searching).
    """
    import torch

    states = np.asarray(states, np.float32)
    build = observation_builder(model.observation_space.shape[0])
    if build is not None and states.shape[1] == 3:
        first = {"zoom_frac": 0.0, "pan_from_start": 0.0, "tilt_from_start": 0.0}
        states = np.stack([build(s, {**first, "steps_undetected": int(s[2] <= 0)}, None) for s in states])
    with torch.no_grad():
        return model.q_net(torch.as_tensor(states)).cpu().numpy()


def greedy_actions(model, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy action and Q-value gap (best minus second best) for each row of ``states``."""
    q = q_values(model, states)
    top2 = np.sort(q, axis=1)[:, -2:]
    return q.argmax(axis=1), top2[:, 1] - top2[:, 0]


def plot_action_map(model, out: Path | str, title: str = "", G: float = 1 / 0.03, n: int = 81) -> dict:
    """PNG of the greedy action over two slices of the state; returns the action shares per slice and the empty-view action."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#98df8a", "#d62728", "#ff9896", "#7f7f7f"]
    cmap = ListedColormap(colours)
    sx = np.linspace(-1, 1, n)
    sa = np.geomspace(0.02, min(G, 30.0), n)  # s_a = 1 at the expected area a_e; log scale covers tiny to frame-filling
    X, A = np.meshgrid(sx, sa)
    states_xa = np.stack([X.ravel(), np.zeros(X.size), A.ravel()], 1)
    act_xa, gap_xa = greedy_actions(model, states_xa)
    q_xa = q_values(model, states_xa).max(axis=1)
    Xs, Ys = np.meshgrid(sx, sx)
    act_xy, _ = greedy_actions(model, np.stack([Xs.ravel(), Ys.ravel(), np.ones(Xs.size)], 1))
    empty, gap = greedy_actions(model, np.zeros((1, 3)))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10.5, 4.2), dpi=110, layout="constrained")
    ax1.pcolormesh(X, A, act_xa.reshape(X.shape), cmap=cmap, vmin=-0.5, vmax=6.5, shading="auto")
    ax1.set_yscale("log")
    ax1.axhline(1.0, color="k", lw=0.8, ls=":")
    ax1.set_xlabel("s_x (target left of centre < 0 < right)")
    ax1.set_ylabel("s_a (1 = expected area a_e)")
    ax1.set_title("s_y = 0")
    mesh = ax2.pcolormesh(Xs, Ys, act_xy.reshape(Xs.shape), cmap=cmap, vmin=-0.5, vmax=6.5, shading="auto")
    ax2.invert_yaxis()  # image convention: s_y > 0 is below the centre
    ax2.set_xlabel("s_x")
    ax2.set_ylabel("s_y (below centre > 0)")
    ax2.set_title("s_a = 1 (expected size)")
    cbar = fig.colorbar(mesh, ax=[ax1, ax2], ticks=range(len(ACTION_NAMES)), fraction=0.04)
    cbar.ax.set_yticklabels(ACTION_NAMES)
    extended = observation_builder(model.observation_space.shape[0]) is not None
    fig.suptitle((title + ": " if title else "") + f"greedy action; nothing detected -> {ACTION_NAMES[int(empty[0])]} "
                 f"(Q gap {float(gap[0]):.2f})" + ("; extended state at the widest zoom, no last action" if extended else ""),
                 fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)

    def shares(actions):
        counts = np.bincount(actions, minlength=len(ACTION_NAMES))
        return {name: round(float(c) / len(actions), 3) for name, c in zip(ACTION_NAMES, counts)}

    # an action gap small against the values themselves means noise decides the greedy action
    return {"s_x by s_a (s_y = 0)": shares(act_xa), "s_x by s_y (s_a = 1)": shares(act_xy),
            "nothing detected": ACTION_NAMES[int(empty[0])],
            "max Q, median over s_x by s_a": round(float(np.median(q_xa)), 2),
            "action gap (best - second), median over s_x by s_a": round(float(np.median(gap_xa)), 3),
            "png": str(out)}
