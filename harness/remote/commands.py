"""``harness serve`` and ``harness serve-bench``: the UDP simulation server and its loopback benchmark."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

__all__ = ["register"]

_DEFAULT_ADDRESS = "127.0.0.1:5555"


def _user_error(message: str) -> Exception:
    from harness.errors import UserError

    return UserError(message)


def serve(
    udp: str = typer.Option(_DEFAULT_ADDRESS, "--udp", help="HOST:PORT to listen on (port 0: any free port)"),
    secret: Optional[str] = typer.Option(None, "--secret", envvar="PTZ_SECRET", show_default=False,
                                         help="shared secret: every datagram must carry its HMAC-SHA256 tag"),
    allow_remote: bool = typer.Option(False, "--allow-remote", help="allow a non-loopback HOST (other machines can connect)"),
    detector: str = typer.Option("yolov8n-onnx", "--detector", help="detector registry name"),
    weights: Optional[Path] = typer.Option(None, "--weights", help="weights file overriding the detector's"),
    max_datagram: int = typer.Option(65507, "--max-datagram", min=512, max=65507, help="largest datagram sent"),
    warmup: bool = typer.Option(True, help="render one frame before serving"),
) -> None:
    """Serve a PTZ simulation over UDP for PTZRemote-v0 clients (protocol: docs/protocol.md)."""
    import logging

    from rich.console import Console

    from .server import PTZServer, ServerConfig, parse_address

    err = Console(stderr=True)
    try:
        host, port = parse_address(udp)
    except ValueError as e:
        raise _user_error(f"--udp: {e}") from None
    from detectors.base import DetectorError
    from detectors.registry import get_entry

    try:
        get_entry(detector)  # an unknown name fails before anything is bound or built
    except DetectorError as e:
        raise _user_error(str(e)) from None
    cfg = ServerConfig(host=host, port=port, detector=detector, secret=secret or None, allow_remote=allow_remote,
                       max_datagram=max_datagram, warmup=warmup)
    try:
        server = PTZServer(cfg)
    except ValueError as e:
        raise _user_error(str(e)) from None
    try:
        server.bind()
    except OSError as e:
        raise _user_error(f"cannot listen on udp://{udp}: {e.strerror or e}") from None
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if allow_remote and not secret:
        err.print("[bold yellow]warning:[/] serving beyond loopback without --secret: anyone who reaches this port "
                  "can drive the simulator")
    try:
        from detectors.registry import make_detector
        from scenes.world import RenderDeviceError

        try:
            server.detector = make_detector(detector, **({"weights": weights} if weights else {}))
            if warmup:
                err.print(f"warming up (world and {detector}) ...")
                server.warm_up()
        except (DetectorError, RenderDeviceError) as e:
            raise _user_error(str(e)) from None
        auth = "HMAC-SHA256" if secret else "none"
        # stdout, flushed: scripts read the port from this line
        print(f"listening on udp://{server.address_text} (detector {detector}, authentication {auth}); Ctrl-C stops",
              flush=True)
        server.serve_forever()
    except KeyboardInterrupt:  # Ctrl-C, during warm-up too: a clean stop, not a traceback
        err.print("stopped")
    finally:
        server.stop()


def serve_bench(
    steps: int = typer.Option(40, min=1, help="env steps per case"),
    pings: int = typer.Option(200, min=1, help="PING round trips"),
    detector: str = typer.Option("yolov8n-onnx", "--detector", help="detector registry name"),
    weights: Optional[Path] = typer.Option(None, "--weights", help="weights file overriding the detector's"),
    address: Optional[str] = typer.Option(None, help="HOST:PORT of a running server (default: start one on 127.0.0.1)"),
    secret: Optional[str] = typer.Option(None, "--secret", envvar="PTZ_SECRET", show_default=False),
    max_datagram: int = typer.Option(1400, "--max-datagram", min=512, max=65507, help="datagram size the client asks for"),
) -> None:
    """Print PING round-trip latency and steps/s of PTZ-v0 in-process and over UDP on loopback."""
    from rich.console import Console
    from rich.table import Table

    from .bench import BenchConfig, run_benchmark
    from .server import parse_address

    if address is not None:
        try:
            parse_address(address)
        except ValueError as e:
            raise _user_error(f"--address: {e}") from None
    err = Console(stderr=True)
    from detectors.base import DetectorError

    from .client import RemoteError, RemoteTimeout

    try:
        rows = run_benchmark(BenchConfig(steps=steps, pings=pings, detector=detector, address=address,
                                         weights=None if weights is None else str(weights),
                                         secret=secret or None, max_datagram=max_datagram),
                             progress=lambda s: err.print(s))
    except (DetectorError, RemoteError, RemoteTimeout) as e:
        raise _user_error(str(e)) from None
    table = Table(title="PTZ UDP bridge, loopback")
    table.add_column("case")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for name, value, unit in rows:
        table.add_row(name, f"{value:.2f}", unit)
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add ``serve`` and ``serve-bench`` to the ``harness`` app."""
    app.command("serve")(serve)
    app.command("serve-bench")(serve_bench)
