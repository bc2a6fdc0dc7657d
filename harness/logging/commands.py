"""``harness view`` and ``harness logging-bench``.

:func:`register` adds the commands to the ``harness`` app (``harness.cli``
lists this module in ``_COMMAND_MODULES``). Nothing heavy is imported until
a command runs.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Optional

import typer

__all__ = ["register", "find_recordings", "find_blueprint", "view_command"]


def _user_error(message: str) -> Exception:
    # Imported here: harness.cli imports this module while it is being set up.
    from harness.errors import UserError

    return UserError(message)


def find_recordings(path: Path) -> list[Path]:
    """The ``.rrd`` files to open: the file itself, or every ``.rrd`` under a run folder (sorted).

    :param path: an ``.rrd`` file or a folder.
    :raises UserError: the path is missing, is not an ``.rrd``, or the folder holds none.
    """
    path = Path(path)
    if not path.exists():
        raise _user_error(f"{path} does not exist")
    if path.is_file():
        if path.suffix.lower() == ".mcap":
            raise _user_error(f"{path} is an MCAP file: open it in Foxglove (https://app.foxglove.dev, or Foxglove desktop); "
                              f"`harness view` opens the episode's .rrd")
        if path.suffix.lower() != ".rrd":
            raise _user_error(f"{path} is not a Rerun recording (.rrd)")
        with open(path, "rb") as f:
            magic = f.read(4)
        if not magic.startswith(b"RRF"):  # "RRF2" in Rerun 0.41; older versions used other digits
            raise _user_error(f"{path} is not a Rerun recording: it does not start with Rerun's file header")
        return [path]
    files = sorted(p for p in path.rglob("*.rrd") if p.is_file())
    if not files:
        raise _user_error(f"no .rrd recordings under {path} (episodes are logged with formats including 'rrd')")
    return files


def find_blueprint(path: Path) -> Optional[Path]:
    """The layout file (``ptz-harness.rbl``) for a recording or run folder, if the logger wrote one.

    :param path: the ``.rrd`` file or folder given to ``harness view``.
    """
    from .rerun_log import BLUEPRINT_NAME

    path = Path(path)
    if path.is_file():
        candidate = path.parent / BLUEPRINT_NAME
        return candidate if candidate.is_file() else None
    return next(iter(sorted(path.rglob(BLUEPRINT_NAME))), None)


def _rerun_executable() -> list[str]:
    """The ``rerun`` CLI of this environment (see :func:`rerun_binary`), else ``python -m rerun_cli``."""
    from .screenshot import rerun_binary

    found = rerun_binary()
    return [str(found)] if found is not None else [sys.executable, "-m", "rerun_cli"]


def view_command(files: list[Path], web: bool = False, web_port: int = 9090, grpc_port: Optional[int] = None,
                 blueprint: Optional[Path] = None) -> list[str]:
    """The command line that opens ``files`` in the Rerun viewer.

    :param files: ``.rrd`` files.
    :param blueprint: a ``.rbl`` layout to open with them (one: every episode shares the application id).
    :param web: serve the web viewer instead of opening a window; bound to 127.0.0.1 only.
    :param web_port: the web viewer's HTTP port.
    :param grpc_port: the gRPC port the viewer serves the data on (default: Rerun's).
    """
    cmd = _rerun_executable()
    if web:
        # --bind covers both the HTTP and the gRPC server (Rerun's default is 0.0.0.0: every interface).
        cmd += ["--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port", str(int(web_port))]
    if grpc_port is not None:
        cmd += ["--port", str(int(grpc_port))]
    return cmd + [str(f) for f in files] + ([str(blueprint)] if blueprint is not None else [])


def register(app: typer.Typer) -> None:
    """Add ``view`` and ``logging-bench`` to the ``harness`` app.

    :param app: the top-level Typer app.
    """

    @app.command("view")
    def view(
        path: Path = typer.Argument(..., help="an episode's .rrd, or a run folder (every .rrd under it)"),
        web: bool = typer.Option(False, "--web", help="serve the web viewer on 127.0.0.1 instead of opening a window"),
        web_port: int = typer.Option(9090, min=0, max=65535, help="web viewer HTTP port (with --web; 0 picks one)"),
        port: Optional[int] = typer.Option(None, min=1, max=65535, help="gRPC port the viewer serves data on"),
        print_only: bool = typer.Option(False, "--print", help="print the rerun command instead of running it"),
        screenshot: Optional[Path] = typer.Option(None, help="save a PNG of the (first) episode from a headless viewer instead"),
        step: Optional[int] = typer.Option(None, min=0, help="with --screenshot: the step to show (default: the last)"),
    ) -> None:
        """Open an episode (.rrd) or a whole run folder in the Rerun viewer; --web serves it on 127.0.0.1 only."""
        from rich.console import Console

        files = find_recordings(path)
        partial = [f for f in files if f.name.endswith(".partial.rrd")]
        blueprint = find_blueprint(path)
        cmd = view_command(files, web=web, web_port=web_port, grpc_port=port, blueprint=blueprint)
        err = Console(stderr=True)
        if screenshot is not None:
            from .screenshot import screenshot_episode

            try:
                problems = screenshot_episode(files, screenshot, step=step, blueprint=blueprint)
            except (TimeoutError, OSError, RuntimeError, ConnectionError) as e:
                raise _user_error(f"no screenshot: the headless Rerun viewer failed ({e}); it needs a Vulkan device "
                                  "(Mesa's lavapipe works)") from e
            for p in problems:
                err.print(f"[yellow]viewer:[/] {p}")
            Console().print(f"wrote {screenshot}")
            return
        if print_only:
            Console().print(" ".join(cmd), soft_wrap=True, highlight=False)
            return
        if partial:
            err.print(f"[yellow]note:[/] {len(partial)} unfinished episode(s) (.partial.rrd) are included as far as they were written")
        if not web and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise _user_error("no display for the Rerun viewer window (DISPLAY is not set): use `harness view --web PATH` "
                              "and open the printed http://127.0.0.1 address (e.g. through an SSH tunnel)")
        err.print(f"opening {len(files)} recording(s) in Rerun" + (f" at http://127.0.0.1:{web_port}" if web else ""))
        try:
            rc = subprocess.call(cmd)
        except KeyboardInterrupt:
            rc = 0
        except OSError as e:
            raise _user_error(f"could not start the Rerun viewer ({e})") from e
        if rc not in (0, -2, 130):
            raise typer.Exit(rc)

    @app.command("logging-bench")
    def logging_bench(
        steps: int = typer.Option(200, min=2, help="steps per case"),
        width: int = typer.Option(320, min=8),
        height: int = typer.Option(240, min=8),
    ) -> None:
        """Print ms per step of episode logging (JPEG frame, boxes, scalars) to MCAP, Rerun and both."""
        from rich.console import Console
        from rich.table import Table

        from .bench import logging_overhead

        figures = logging_overhead(steps, width=width, height=height, verbose=False)
        table = Table(title=f"episode logging, {width}x{height}, {steps} steps (target: <= 3 ms/step, 10% of an env step)")
        table.add_column("case")
        table.add_column("ms", justify="right")
        names = {"both": "MCAP + Rerun, per step", "both_cpu": "MCAP + Rerun, CPU time per step (all threads)",
                 "mcap": "MCAP only, per step", "rrd": "Rerun only, per step", "jpeg": "JPEG encoding alone, per step",
                 "close_ms": "closing an episode (both)"}
        for key, value in figures.items():
            table.add_row(names.get(key, key), f"{value:.2f}")
        Console().print(table)
