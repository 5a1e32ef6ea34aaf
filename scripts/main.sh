#!/usr/bin/env bash
# The main job: the default 2D sponge sneeze on 2 MPI ranks (about 2.5 minutes on 2 cores),
# written to output/sneeze/. Sets up on first use. Extra arguments go to
# `porodolfinx sneeze`, e.g. `bash scripts/main.sh my.toml --output DIR` or `--dim 3`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$repo"
exec mpirun -n 2 porodolfinx sneeze --output output/sneeze "$@"
