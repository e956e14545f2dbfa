#!/usr/bin/env bash
# Installs everything the pipeline and its tests need into ./.venv (idempotent; seconds when done).
#   - Debian packages: headless GL (EGL via Mesa, OSMesa as fallback), graphviz for `snakemake --dag`,
#     FFmpeg's libraries (LeRobot's video decoding through torchcodec), poppler-utils (pdftotext for a figure test).
#   - Python packages pinned in tools/requirements.txt, then sam2 (no CUDA build) and afa itself.
# Re-running is cheap: a stamp records the hash of the requirement files.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv

# A Python >= 3.12 (LeRobot 0.6 needs it): $PYTHON, else python3.13/python3.12/python3 on PATH, else pyenv's.
py_ok() { "$1" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1; }
find_python() {
  if [ -n "${PYTHON:-}" ]; then
    py_ok "$PYTHON" && { echo "$PYTHON"; return; }
    echo "[install] PYTHON=$PYTHON is not a Python >= 3.12" >&2; return 1
  fi
  local c
  for c in python3.12 python3.13 python3; do
    command -v "$c" >/dev/null 2>&1 && py_ok "$(command -v "$c")" && { command -v "$c"; return; }
  done
  for c in "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.12*/bin/python "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.13*/bin/python; do
    [ -x "$c" ] && py_ok "$c" && { echo "$c"; return; }
  done
  return 1
}
if [ -x "$VENV/bin/python" ] && ! py_ok "$VENV/bin/python"; then
  echo "[install] $VENV is Python $("$VENV/bin/python" -c 'import platform; print(platform.python_version())'); the project needs >= 3.12: rebuilding it"
  rm -rf "$VENV"
fi
if [ ! -x "$VENV/bin/python" ]; then
  PY=$(find_python) || {
    echo "[install] no Python >= 3.12 found. Install one (e.g. 'pyenv install 3.12', or Debian 13's python3)"
    echo "          and rerun, or point PYTHON= at it: PYTHON=/path/to/python3.12 bash tools/install.sh"
    exit 1
  }
fi
STAMP=$VENV/.afa-install-stamp

need_apt=()
for pkg in libegl1 libgl1-mesa-dri libosmesa6 graphviz ffmpeg poppler-utils; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "[install] Debian packages: ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

want=$(cat tools/requirements.txt pyproject.toml | sha256sum | cut -d' ' -f1)
if [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  echo "[install] .venv is up to date"
  exit 0
fi

[ -x "$VENV/bin/python" ] || { echo "[install] creating $VENV with $PY"; "$PY" -m venv "$VENV"; }
echo "[install] Python packages (first run: a few minutes; torch is large)"
LOG=$VENV/install.log
: > "$LOG"
pipi() { "$VENV/bin/pip" install -q --disable-pip-version-check "$@" >>"$LOG" 2>&1 || { tail -n 40 "$LOG"; echo "[install] pip install $* failed (full log: $LOG)"; exit 1; }; }
pipi --upgrade pip
pipi -r tools/requirements.txt
"$VENV/bin/python" -c "import torch, torchvision, timm, metaworld" # fails loudly if the stack is broken
# sam2's setup.py would compile a CUDA extension; its Python code needs none.
SAM2_BUILD_CUDA=0 pipi --no-deps --no-build-isolation sam2==1.1.0
pipi --no-deps -e .
"$VENV/bin/python" -c "import torch, torchvision.ops, timm, transformers, metaworld, mujoco, sam2, afa; print('[install] ok: torch', torch.__version__, '| mujoco', mujoco.__version__)"
echo "$want" > "$STAMP"
