#!/usr/bin/env bash
# Idempotent set-up, sourced by scripts/main.sh and scripts/test.sh:
#   1. a Vulkan driver SAPIEN can use (Mesa lavapipe >= 24.3 from bookworm-backports),
#   2. a dependency environment with the pinned packages of requirements.lock, shared
#      between checkouts and keyed by the lock file's hash (the first run installs
#      several GB of PyTorch from this machine's local files; later runs are quick),
#   3. this checkout's own .venv, which sees those packages and has `harness` installed,
#   4. weights derived from the shipped ones (Faster R-CNN in ONNX: too large to commit).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
CACHE="${PTZ_HARNESS_CACHE:-$HOME/.cache/ptz-harness}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" "$CACHE"
chmod 700 "$XDG_RUNTIME_DIR" 2>/dev/null || true

say() { printf '[setup] %s\n' "$*" >&2; }

# --- 1. Vulkan driver -----------------------------------------------------------
mesa_ok() {
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null) || return 1
  dpkg --compare-versions "$v" ge 24.3
}
if command -v nvidia-smi >/dev/null 2>&1; then
  say "NVIDIA driver found: SAPIEN renders on the GPU"
elif ! mesa_ok; then
  if [ "$(id -u)" != 0 ] || [ ! -f /etc/debian_version ]; then
    say "SAPIEN needs Mesa's lavapipe 24.3 or newer (Vulkan extension VK_KHR_external_semaphore_fd)."
    say "This set-up installs it only as root on Debian 12. Run instead, as root:"
    say "  echo 'deb http://deb.debian.org/debian bookworm-backports main' > /etc/apt/sources.list.d/backports.list"
    say "  apt-get update && apt-get install -y -t bookworm-backports mesa-vulkan-drivers libvulkan1"
    say "(other systems: install a Vulkan ICD for your GPU, or Mesa >= 24.3 lavapipe)"
    exit 1
  fi
  say "installing Mesa lavapipe from bookworm-backports (Debian 12's Mesa 22.3 is too old for SAPIEN)"
  src=/etc/apt/sources.list.d/bookworm-backports.sources
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' > "$src"
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers libvulkan1 >/dev/null
  apt-get install -y -qq fonts-dejavu-core >/dev/null || true
fi

# --- 2. shared dependency environment ------------------------------------------------
LOCK_HASH=$(cat "$ROOT/requirements.lock" | sha256sum | cut -c1-12)
DEPS="$CACHE/deps-$LOCK_HASH"
if [ ! -f "$DEPS/.complete" ]; then
  say "installing pinned dependencies into $DEPS (first run: several minutes)"
  rm -rf "$DEPS"
  "$PY" -m venv "$DEPS"
  "$DEPS/bin/pip" install -q --upgrade pip
  # torch and torchvision first, from this machine's local files where pip finds them
  "$DEPS/bin/pip" install -q "$(grep '^torch==' "$ROOT/requirements.lock")" "$(grep '^torchvision==' "$ROOT/requirements.lock")"
  "$DEPS/bin/pip" install -q -r "$ROOT/requirements.lock"
  touch "$DEPS/.complete"
fi
DEPS_SITE=$("$DEPS/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')

# --- 3. this checkout's environment ------------------------------------------------------
VENV="$ROOT/.venv"
STAMP="$VENV/.ptz-stamp"
WANT="$LOCK_HASH $(sha256sum "$ROOT/pyproject.toml" | cut -c1-12) $ROOT"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
  say "preparing $VENV"
  rm -rf "$VENV"
  "$PY" -m venv "$VENV"
  SITE=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  echo "$DEPS_SITE" > "$SITE/ptz_harness_deps.pth"
  "$VENV/bin/pip" install -q --no-deps --no-build-isolation -e "$ROOT"
  echo "$WANT" > "$STAMP"
fi
export PATH="$VENV/bin:$DEPS/bin:$PATH"
export YOLO_OFFLINE=1
export YOLO_CONFIG_DIR="$ROOT/.cache/ultralytics"
export MPLBACKEND=Agg
# a progress bar written to a log (not a terminal) redraws every 0.1 s and floods it: every 30 s there
[ -t 2 ] || export TQDM_MININTERVAL="${TQDM_MININTERVAL:-30}"
mkdir -p "$YOLO_CONFIG_DIR"

# --- 4. derived weights ------------------------------------------------------------------
# Faster R-CNN's ONNX file is too large to commit; export it from the shipped weights
# (again whenever those are newer than the export, e.g. after a pull that retrained them).
W="$ROOT/detectors/weights"
if [ -f "$W/frcnn.pt" ] && { [ ! -f "$W/frcnn.onnx" ] || [ "$W/frcnn.pt" -nt "$W/frcnn.onnx" ]; }; then
  say "exporting detectors/weights/frcnn.onnx from frcnn.pt"
  mkdir -p "$ROOT/.cache"
  if ! (cd "$ROOT" && "$VENV/bin/python" -m harness.cli detectors export frcnn >/dev/null 2>"$ROOT/.cache/frcnn-export.log"); then
    cat "$ROOT/.cache/frcnn-export.log" >&2
    say "exporting frcnn.onnx failed (log above)"
    exit 1
  fi
fi
