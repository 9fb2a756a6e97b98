#!/usr/bin/env bash
# Set up (if needed), lint (ruff: pyflakes, pycodestyle, import order) and run the test suite (headless GL
# through EGL; viewer tests under Xvfb). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
.venv/bin/ruff check .
exec .venv/bin/python -m pytest -q "$@"
