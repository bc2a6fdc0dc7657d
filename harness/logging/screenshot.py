"""A screenshot of an episode in a headless Rerun viewer (for the README, reports and checks).

Uses ``rerun.experimental.ViewerClient`` (rerun-sdk 0.41): it spawns a
viewer without a window, which needs a Vulkan device; Mesa's lavapipe (the
one SAPIEN uses on CPU machines) works. The viewer also says which views
failed to draw something, which :func:`screenshot_episode` returns.
"""

from __future__ import annotations

import os
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

__all__ = ["rerun_binary", "screenshot_episode"]


def rerun_binary() -> Optional[Path]:
    """The ``rerun`` viewer executable of this environment, or None.

    Looked for beside this Python (a plain virtual environment), then inside the ``rerun_cli``
    package (where it sits when the packages live in another environment, as with
    ``scripts/setup.sh``'s shared dependency environment), then on ``PATH``.
    """
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file():
        return beside
    try:
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / "rerun"
        if bundled.is_file():
            return bundled
    except ImportError:
        pass
    found = shutil.which("rerun")
    return Path(found) if found else None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def screenshot_episode(
    files: Sequence[str | Path],
    out_png: str | Path,
    step: Optional[int] = None,
    blueprint: Optional[str | Path] = None,
    settle_s: float = 4.0,
    timeout_s: float = 60.0,
) -> list[str]:
    """Open recordings in a headless viewer, go to ``step`` and save a PNG (1920x1080).

    :param files: ``.rrd`` files; the first one is shown.
    :param out_png: the PNG to write.
    :param step: the step to show (default: the last).
    :param blueprint: a ``.rbl`` layout to apply first.
    :param settle_s: seconds to let the viewer fetch and draw after moving the time cursor.
    :param timeout_s: how long to wait for the files to load.
    :returns: the problems the viewer's views reported ("view: summary"), empty when all drew cleanly.
    """
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg-runtime")
    os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
    from rerun.experimental import ViewerClient

    exe = rerun_binary()
    viewer = ViewerClient.spawn(headless=True, port=_free_port(), hide_welcome_screen=True,
                                executable_path=str(exe) if exe is not None else None)
    try:
        if blueprint is not None:
            # Opened first and without navigating: opening it last would leave no recording active.
            viewer.open(str(blueprint), navigate=False)
        viewer.open([str(f) for f in files][:1])
        if len(files) > 1:
            viewer.open([str(f) for f in files[1:]], navigate=False)
        deadline = time.monotonic() + timeout_s
        while True:
            state = viewer.get_state()
            recs = [r for r in state.recordings if r.timelines]
            if not state.loading and recs:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"the viewer did not finish loading {files[0]} in {timeout_s:.0f} s")
            time.sleep(0.5)
        if step is None:
            steps = [t for r in recs for t in r.timelines if t.name == "step" and t.end is not None]
            step = int(steps[0].end) if steps else 0
        viewer.set_time("step", sequence=int(step), play_state="paused")
        time.sleep(settle_s)
        Path(out_png).parent.mkdir(parents=True, exist_ok=True)
        viewer.save_screenshot(str(out_png))
        return [f"{v.name}: {r.severity}: {r.summary}" for v in viewer.get_state().views for r in v.reports]
    finally:
        viewer.quit()
