"""Run manifests: what a run was, so its results can be trusted and repeated.

:func:`write_manifest` writes ``<run_dir>/manifest.json`` next to a run's
results: the resolved config, the seeds, package versions, the git revision
of this checkout (and whether it had uncommitted changes), the machine and
the timings. It is written to a temporary name and renamed, so a reader
never sees half a manifest, and it may be written again (e.g. at the start
of a run and with the final timings at its end).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import shutil
import socket
import subprocess
import sys
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

__all__ = ["MANIFEST_NAME", "KEY_PACKAGES", "write_manifest", "read_manifest", "git_info", "machine_info", "package_versions"]

MANIFEST_NAME = "manifest.json"
SCHEMA_VERSION = 1

#: Packages whose versions decide what a run computes; listed first, then every installed distribution.
KEY_PACKAGES: tuple[str, ...] = (
    "ptz-harness", "sapien", "numpy", "scipy", "torch", "torchvision", "ultralytics", "onnxruntime", "stable-baselines3",
    "gymnasium", "pydantic", "opencv-python-headless", "rerun-sdk", "mcap", "mcap-protobuf-support",
    "foxglove-schemas-protobuf", "protobuf",
)

_REPO_ROOT = Path(__file__).resolve().parent.parent


def _jsonable(o: Any) -> Any:
    """``json.dumps`` fallback: pydantic models, dataclasses, numpy values, paths, sets."""
    if hasattr(o, "model_dump"):
        return o.model_dump(mode="json")
    if is_dataclass(o) and not isinstance(o, type):
        return asdict(o)
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, (set, frozenset)):
        return sorted(o, key=str)
    if isinstance(o, (_dt.datetime, _dt.date)):
        return o.isoformat()
    return str(o)


def package_versions(all_packages: bool = True) -> dict[str, Any]:
    """Versions of :data:`KEY_PACKAGES` (None where missing) and, optionally, of every installed distribution.

    :param all_packages: also list every distribution (``pip freeze`` in a dict).
    """
    import importlib.metadata as md

    key: dict[str, Optional[str]] = {}
    for name in KEY_PACKAGES:
        try:
            key[name] = md.version(name)
        except md.PackageNotFoundError:
            key[name] = None
    out: dict[str, Any] = {"key": key}
    if all_packages:
        found: dict[str, str] = {}
        for dist in md.distributions():
            name = dist.metadata.get("Name")
            if name:
                found.setdefault(name.lower(), dist.version)
        out["all"] = dict(sorted(found.items()))
    return out


def _git(args: Sequence[str], cwd: Path, strip: bool = True) -> Optional[str]:
    try:
        res = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if res.returncode != 0:
        return None
    return res.stdout.strip() if strip else res.stdout


def git_info(root: Optional[Path] = None) -> dict[str, Any]:
    """The git revision of the checkout the code runs from.

    :param root: the repository (default: the one holding this package).
    :returns: ``revision``, ``short``, ``branch``, ``dirty`` (uncommitted changes to tracked files), the
        paths changed (at most 50) and ``describe``; ``revision`` None outside a repository or without git.
    """
    root = Path(root) if root is not None else _REPO_ROOT
    rev = _git(["rev-parse", "HEAD"], root) if shutil.which("git") else None
    if rev is None:
        return {"revision": None, "reason": "not a git checkout, or git is not installed", "root": str(root)}
    # Not stripped: porcelain lines start with a two-letter status that may begin with a space.
    status = _git(["status", "--porcelain", "--untracked-files=no"], root, strip=False) or ""
    changed = [line[3:] for line in status.splitlines() if line.strip()]
    return {
        "revision": rev,
        "short": rev[:12],
        "branch": _git(["rev-parse", "--abbrev-ref", "HEAD"], root),
        "describe": _git(["describe", "--always", "--dirty", "--tags"], root),
        "dirty": bool(changed),
        "changed": changed[:50],
        "root": str(root),
    }


def _cpu_model() -> Optional[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def _memory_gib() -> Optional[float]:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return round(int(line.split()[1]) / 2**20, 1)
    except (OSError, ValueError, IndexError):
        pass
    return None


def _gpus() -> list[str]:
    # nvidia-smi only: asking torch would import it (seconds) just to write a manifest.
    if not shutil.which("nvidia-smi"):
        return []
    try:
        res = subprocess.run(["nvidia-smi", "--query-gpu=name,memory.total,driver_version", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return []
    return [line.strip() for line in res.stdout.splitlines() if line.strip()] if res.returncode == 0 else []


def machine_info() -> dict[str, Any]:
    """Host, OS, Python, CPU (model, logical cores, cores this process may use), memory and GPUs."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {
        "hostname": socket.gethostname(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "python_executable": sys.executable,
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpu_usable": usable,
        "memory_gib": _memory_gib(),
        "gpus": _gpus(),
    }


def write_manifest(
    run_dir: str | Path,
    config: Mapping[str, Any],
    seeds: Sequence[int],
    timings: Mapping[str, Any],
    extra: Optional[Mapping[str, Any]] = None,
    all_packages: bool = True,
) -> Path:
    """Write ``<run_dir>/manifest.json``.

    :param run_dir: the run's results folder (created).
    :param config: the resolved config (JSON-like; pydantic models and dataclasses are converted).
    :param seeds: every seed the run used.
    :param timings: wall times (e.g. ``{"total_s": ..., "per_episode_s": ...}``), written as given.
    :param extra: anything else to record, under ``extra``.
    :param all_packages: list every installed distribution, not only :data:`KEY_PACKAGES`.
    :returns: the manifest's path.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    config_json = json.dumps(config, default=_jsonable, sort_keys=True)
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "written_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else [],
        "cwd": os.getcwd(),
        "config": json.loads(config_json),
        # A digest of the resolved config: runs with the same one compare directly.
        "config_sha256": hashlib.sha256(config_json.encode()).hexdigest(),
        "seeds": [int(s) for s in seeds],
        "timings": json.loads(json.dumps(dict(timings), default=_jsonable)),
        "git": git_info(),
        "packages": package_versions(all_packages),
        "machine": machine_info(),
    }
    if extra:
        manifest["extra"] = json.loads(json.dumps(dict(extra), default=_jsonable))
    path = run_dir / MANIFEST_NAME
    tmp = path.with_name(f".{MANIFEST_NAME}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    os.replace(tmp, path)
    return path


def read_manifest(run_dir_or_path: str | Path) -> dict[str, Any]:
    """Read a manifest, given its run folder or its path.

    :param run_dir_or_path: the run folder or ``manifest.json``.
    """
    p = Path(run_dir_or_path)
    if p.is_dir():
        p = p / MANIFEST_NAME
    return json.loads(p.read_text())
