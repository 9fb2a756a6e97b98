#!/usr/bin/env bash
# Set up (if needed) and run the test suite (headless GL through EGL; viewer tests under Xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
exec .venv/bin/python -m pytest -q "$@"
