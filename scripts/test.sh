#!/usr/bin/env bash
# Set up (see setup.sh), then run every check CI runs:
#   ruff, the import-linter layer contracts, the core tests with Qt made unimportable,
#   and the whole test suite (GUI tests under Xvfb via pytest-xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
echo "== ruff" >&2
.venv/bin/ruff check renderer crystal_studio ui tests bench
echo "== import contracts" >&2
.venv/bin/lint-imports
echo "== core tests without Qt" >&2
CRYSTAL_STUDIO_BLOCK_QT=1 .venv/bin/python -m pytest -q -p no:xvfb -p no:pytest-qt \
  tests/renderer tests/domain tests/cli tests/batch tests/robustness "$@"
echo "== all tests" >&2
.venv/bin/python -m pytest -q "$@"
