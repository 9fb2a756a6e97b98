#!/usr/bin/env bash
# Installs what splatview needs on a Debian/Ubuntu machine with Python >= 3.11:
#   (the X11 client libraries are what the glfw wheel links against for the viewer window)
#   system packages (Mesa EGL/OSMesa for headless GL, Xvfb for the viewer tests) via apt-get when missing,
#   a virtual environment in .venv and the package with its dev extra (pip, editable).
# Safe to run repeatedly: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
if ! command -v "$PY" >/dev/null 2>&1; then
  echo "splatview setup: $PY not found; install Python 3.11 or newer (apt-get install python3 python3-venv)" >&2
  exit 1
fi
if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
  echo "splatview setup: Python >= 3.11 needed, found $("$PY" --version 2>&1)" >&2
  exit 1
fi

# --- system packages --------------------------------------------------------------------------
PKGS=(libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libgl1 xvfb xauth libx11-6 libxrandr2 libxinerama1 libxcursor1 libxi6)
missing=()
if command -v dpkg-query >/dev/null 2>&1; then
  for p in "${PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
fi
if ((${#missing[@]})); then
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; fi
  fi
  if [[ $(id -u) -eq 0 || -n $SUDO ]] && command -v apt-get >/dev/null 2>&1; then
    echo "splatview setup: installing system packages: ${missing[*]}"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "splatview setup: missing system packages ${missing[*]} and no apt-get/root to install them;" >&2
    echo "  install them yourself (apt-get install ${missing[*]}), then rerun" >&2
    exit 1
  fi
fi

# --- python environment -------------------------------------------------------------------------
if [[ ! -x .venv/bin/python ]]; then
  "$PY" -m venv .venv || { echo "splatview setup: python venv failed (apt-get install python3-venv)" >&2; exit 1; }
fi
stamp=.venv/.splatview-installed
if [[ ! -f $stamp || pyproject.toml -nt $stamp ]]; then
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e ".[dev]"
  touch "$stamp"
fi
