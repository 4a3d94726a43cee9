#!/usr/bin/env bash
# Set up (see setup.sh), then run every check CI runs:
#   ruff, the import-linter layer contracts, the core tests with Qt made unimportable,
#   the tangent and shading tests once more compiled for a generic CPU, and the GUI
#   tests (under Xvfb via pytest-xvfb); every other test runs once, and each run ends
#   with its slowest tests.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
echo "== ruff" >&2
.venv/bin/ruff check renderer crystal_studio ui tests bench
echo "== import contracts" >&2
.venv/bin/lint-imports
# Every test runs once: the core folders with Qt made unimportable, then the GUI tests.
CORE=(tests/renderer tests/domain tests/cli tests/batch tests/robustness)
for d in tests/*/; do  # a new test folder must join one of the two runs
  d=${d%/}
  case $d in tests/ui | tests/data | tests/__pycache__) continue ;; esac
  [[ " ${CORE[*]} " == *" $d "* ]] || {
    echo "test.sh: $d is in neither run; add it to CORE" >&2; exit 1; }
done
echo "== core tests without Qt" >&2
CRYSTAL_STUDIO_BLOCK_QT=1 .venv/bin/python -m pytest -q -p no:xvfb -p no:pytest-qt \
  --durations=25 "${CORE[@]}" "$@"
# The tangent and shading tests again, compiled for a generic x86-64 CPU (no FMA, no
# AVX): a float path that only this machine's CPU takes shows up here, not on the next
# machine. Its own cache folder, so the host-CPU kernels are not mixed with these.
echo "== tangent and shading tests, NUMBA_CPU_NAME=generic" >&2
CRYSTAL_STUDIO_BLOCK_QT=1 NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR="$NUMBA_CACHE_DIR/generic" \
  .venv/bin/python -m pytest -q -p no:xvfb -p no:pytest-qt --durations=5 \
  tests/domain/test_tangents.py tests/domain/test_mikktspace_reference.py \
  tests/renderer/test_analytic.py "$@"
echo "== GUI tests (Xvfb)" >&2
.venv/bin/python -m pytest -q --durations=25 tests/ui "$@"
