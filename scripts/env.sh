# Sourced by the entry scripts: Open MPI as root, a quiet JIT, the venv first on PATH.
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
export PATH="${PORODOLFINX_VENV:-$repo/.venv}/bin:$PATH"
export MPLBACKEND=Agg
export OPENBLAS_NUM_THREADS=1  # one thread per MPI rank, whichever OpenBLAS build is installed
