#!/usr/bin/env bash
# Idempotent set-up on Debian bookworm (as root): Debian's FEniCSx stack, a venv made
# from /usr/bin/python3 with --system-site-packages, and porodolfinx installed into it
# (editable, --no-deps, so Debian's numpy/petsc4py/dolfinx are never replaced).
# Quick (about a second) when everything is already there.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${PORODOLFINX_VENV:-$repo/.venv}"

# libopenblas0-serial: MUMPS factorises in dense BLAS-3 kernels, 3-7x faster on OpenBLAS than
# on Debian's default reference BLAS (benchmarks/results/mumps_blas.md); the serial build, so
# that MPI ranks do not oversubscribe the cores. It becomes the system's libblas.so.3.
packages=(python3-dolfinx-real python3-dolfinx-mpc python3-petsc4py python3-mpi4py openmpi-bin
          python3-gmsh python3-scipy python3-matplotlib python3-pytest python3-venv python3-pip
          python3-setuptools libopenblas0-serial)

missing=()
for pkg in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
    echo "setup: installing Debian packages: ${missing[*]}"
    if [ "$(id -u)" -ne 0 ]; then
        echo "setup: error: installing packages needs root (run as root or: sudo apt-get install ${missing[*]})" >&2
        exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

multiarch="$(uname -m)-linux-gnu"
case "$(readlink -f "/usr/lib/$multiarch/libblas.so.3" || true)" in
    */blas/libblas.so*) echo "setup: warning: libblas.so.3 is the reference BLAS: MUMPS runs 3-7x slower;" \
                             "update-alternatives --config libblas.so.3-$multiarch selects OpenBLAS" >&2 ;;
esac

# Debian's dolfinx, petsc4py and mpi4py use Open MPI; MPICH's mpirun would run serial copies.
if [ "$(readlink -f "$(command -v mpirun)")" != "$(readlink -f /usr/bin/mpirun.openmpi)" ]; then
    echo "setup: warning: mpirun is not Open MPI's; use /usr/bin/mpirun.openmpi" >&2
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "setup: creating venv $venv"
    /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
if ! (cd / && "$venv/bin/python" -c "import porodolfinx, geometry.sponge, dolfinx, dolfinx_mpc, gmsh") 2>/dev/null \
   || [ ! -e "$venv/bin/porodolfinx" ]; then
    echo "setup: installing porodolfinx into $venv"
    "$venv/bin/python" -m pip install -q --no-deps --no-build-isolation -c "$repo/constraints.txt" -e "$repo"
fi
