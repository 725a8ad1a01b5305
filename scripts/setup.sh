#!/usr/bin/env bash
# Create .venv and install rnr with its dev tools. Safe to re-run (it only installs what is missing).
#
#   TORCH_SPEC   torch requirement installed first (default: torch==2.13.0, the CPU wheel on this
#                project's machines). A GPU user sets e.g. TORCH_SPEC=torch==2.13.0 and
#                TORCH_INDEX=https://download.pytorch.org/whl/cu128, or installs torch into
#                .venv beforehand: an installed torch 2.x is kept as it is.
#   PYTHON       interpreter for the venv (default: python3.11, else python3)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-$(command -v python3.11 || command -v python3)}
TORCH_SPEC=${TORCH_SPEC:-torch==2.13.0}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
  if [ -n "${TORCH_INDEX:-}" ]; then
    .venv/bin/pip install --quiet "$TORCH_SPEC" --index-url "$TORCH_INDEX" 2>&1 | { grep -v "^WARNING: Location" || true; }
  else
    .venv/bin/pip install --quiet "$TORCH_SPEC" 2>&1 | { grep -v "^WARNING: Location" || true; }
  fi
fi
if ! .venv/bin/pip install --quiet -e '.[dev]' >.venv/pip-install.log 2>&1; then
  grep -v "^WARNING: Location" .venv/pip-install.log >&2
  echo "setup: pip install failed (full log: .venv/pip-install.log)" >&2
  exit 1
fi
.venv/bin/python -c "import rnr, torch, dvc; print(f'rnr {rnr.__version__}, torch {torch.__version__}, python', __import__('sys').version.split()[0])"
