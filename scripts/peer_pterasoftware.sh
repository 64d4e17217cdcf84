#!/usr/bin/env bash
# Fluid peer benchmark against PteraSoftware 5.1.0 (issue 7, item 2): creates the Python virtual environment
# with pterasoftware==5.1.0 and matplotlib if missing, then runs scripts/peer_pterasoftware.py, which builds
# examples/peer_uvlm.rs, runs both solvers on the same case and writes validation/peer_pterasoftware.md
# and .png.
#   PTERA_VENV   the venv directory (default: ./.venv-ptera in the repository)
#   CARGO_TARGET_DIR is honoured for the flapfsi build.
# Arguments are passed on to the Python script (e.g. --free, --cycles 3; see --help).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${PTERA_VENV:-$ROOT/.venv-ptera}"
if ! "$VENV/bin/python" -c "import pterasoftware, matplotlib, sys; assert pterasoftware.__name__" 2>/dev/null \
   || [ "$("$VENV/bin/python" -c 'import importlib.metadata as m; print(m.version("pterasoftware"))' 2>/dev/null)" != "5.1.0" ]; then
    echo "peer_pterasoftware: creating $VENV with pterasoftware==5.1.0" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet "pterasoftware==5.1.0" matplotlib
fi
exec "$VENV/bin/python" "$ROOT/scripts/peer_pterasoftware.py" "$@"
