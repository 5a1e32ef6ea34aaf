#!/usr/bin/env bash
# The main job. Sets up on first use. Until the sneeze demo lands this regenerates the
# paper's 1D figures with the reduced solver (demos/paper_1d_figures.py).
# Extra arguments go to the demo, e.g. `bash scripts/main.sh --output DIR`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$repo"
python demos/paper_1d_figures.py "$@"
