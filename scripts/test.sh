#!/usr/bin/env bash
# The test suite, serial and under `mpirun -n 2` (Open MPI). Sets up on first use.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -k reduced`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$repo"
echo "== pytest, serial"
python -m pytest -p no:cacheprovider "$@"
echo "== pytest, mpirun -n 2"
mpirun -n 2 --timeout 3000 bash "$here/pytest-rank.sh" "$@"
