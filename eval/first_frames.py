"""What the camera sees on each suite scenario's first frame: the target's size and each detector's confidence.

This is the check that a world and camera are in the paper's regime (Table 1's
"detector alone" is 0.65-0.83): the target must be in view and detectable
before any action, and the far road must stay harder than the near one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .suite import cell_scenario, expand_suite, load_suite

__all__ = ["FirstFrameRow", "first_frames", "summary"]


@dataclass
class FirstFrameRow:
    """One suite cell's first frames, summarised over its episodes.

    :param subject: what the camera is aimed at: ``"target"``, or ``"decoy"`` in a cell with
        ``aim: decoy`` (the false-target suite), where the confidence is the decoy's: how surely
        the detector takes it for a vehicle.
    :param heights_px: the subject's box height per episode (0 when it is not in view).
    :param confidence: detector name -> the subject's confidence per episode (the best
        ``vehicle`` score on a box overlapping its ground-truth box; 0 when none).
    """

    suite: str
    cell: str
    subject: str = "target"
    heights_px: list[float] = field(default_factory=list)
    area_frac: list[float] = field(default_factory=list)
    confidence: dict[str, list[float]] = field(default_factory=dict)


def _target_confidence(detections, box) -> float:
    x0, y0, x1, y1 = box
    best = 0.0
    for b, s, c in zip(detections.boxes, detections.scores, detections.class_ids):
        if c == 0 and min(b[2], x1) > max(b[0], x0) and min(b[3], y1) > max(b[1], y0):
            best = max(best, float(s))
    return best


def first_frames(suite_name: str, detectors: list[str] | None = None, episodes: int = 8,
                 weights: str | None = None) -> list[FirstFrameRow]:
    """Render the first frame of ``episodes`` scenarios of every cell of a suite (a group suite: of each part).

    :param detectors: registry names (default: the suite's).
    :param weights: weights for the one detector named (a candidate not yet shipped).
    """
    if weights is not None and (not detectors or len(detectors) != 1):
        raise ValueError("weights need exactly one detector named")
    from detectors.registry import make_detector
    from scenes.world import World

    world = World().build()
    rows = []
    made: dict = {}
    for suite in expand_suite(load_suite(suite_name)):
        names = detectors or suite.detectors
        for name in names:
            if name not in made:
                made[name] = make_detector(name, **({"weights": weights} if weights else {}))
        for i, cell in enumerate(suite.cells):
            subject = "decoy" if cell.aim == "decoy" else "target"
            row = FirstFrameRow(suite.name, cell.name, subject, confidence={n: [] for n in names})
            for ep in range(episodes):
                frame = world.initialize(cell_scenario(suite, i, ep))
                t = frame.target if subject == "target" else next((o for o in frame.objects if o.cls == "decoy"), None)
                h, w = frame.rgb.shape[:2]
                if t is None:
                    row.heights_px.append(0.0)
                    row.area_frac.append(0.0)
                else:
                    row.heights_px.append(t.box[3] - t.box[1])
                    row.area_frac.append((t.box[2] - t.box[0]) * (t.box[3] - t.box[1]) / (w * h))
                for n in names:
                    row.confidence[n].append(0.0 if t is None else _target_confidence(made[n].detect(frame.rgb), t.box))
            rows.append(row)
    world.close()
    return rows


def summary(row: FirstFrameRow) -> dict:
    """Median subject height and area, share in view, and per detector the mean confidence and the
    share of episodes with a ``vehicle`` box of 0.5 or more on the subject (for a decoy: taken for a vehicle)."""
    hs = np.array(row.heights_px)
    return {
        "in_view": float(np.mean(hs > 0)),
        "height_median_px": float(np.median(hs)),
        "area_median": float(np.median(row.area_frac)),
        **{f"conf {n}": float(np.mean(c)) for n, c in row.confidence.items()},
        **{f"vehicle 0.5+ {n}": float(np.mean(np.array(c) >= 0.5)) for n, c in row.confidence.items()},
    }
