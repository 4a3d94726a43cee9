#!/usr/bin/env bash
# Set up (see setup.sh) and open the studio; arguments go to `crystal-studio`
# (no argument: the default preset, crystal-sphere).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
exec .venv/bin/crystal-studio "$@"
