#!/usr/bin/env bash
# Set up (if needed) and run the main job: the viewer on the built-in demo scene. With no display it
# renders the demo headless to a PNG and prints where. Extra arguments go to `splatview`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
exec .venv/bin/splatview "$@"
