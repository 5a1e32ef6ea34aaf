"""Regenerate the regression data of tests/test_regression.py (serial, from the repository root):

    /usr/bin/python3 tests/data/regenerate.py

Run only when a change of results is intended, and explain the change in the commit.
"""

import sys
from pathlib import Path

import numpy as np

from porodolfinx.config import Config

HERE = Path(__file__).parent
REDUCED_CASES = {
    "reduced_pulse_compressible": dict(model=dict(kind="compressible_matrix"), muscle=dict(kind="pulse")),
    "reduced_pulse_incompressible": dict(model=dict(kind="doubly_incompressible"), muscle=dict(kind="pulse")),
    "reduced_wave_incompressible": dict(model=dict(kind="doubly_incompressible"),
                                        muscle=dict(kind="travelling", S0=0.1, U=1.0)),
}
REDUCED_COARSE = dict(domain=dict(cells=64), time=dict(t_end=5.0), output=dict(interval=0.5),
                      reduced=dict(derivative="spectral", integrator="DOP853", rtol=1e-10, atol=1e-12))
FEM_CASES = {
    "fem1d_pulse_compressible": dict(model=dict(kind="compressible_matrix"), muscle=dict(kind="pulse")),
    "fem1d_pulse_incompressible": dict(model=dict(kind="doubly_incompressible"), muscle=dict(kind="pulse")),
}
FEM_COARSE = dict(domain=dict(cells=32), time=dict(t_end=2.0, dt=0.1), output=dict(interval=0.5))


def case_config(name: str) -> Config:
    if name in REDUCED_CASES:
        return Config().replace(**REDUCED_COARSE, **REDUCED_CASES[name])
    return Config().replace(**FEM_COARSE, **FEM_CASES[name])


def solve(name: str, comm=None):
    """(x, t, fields, series) of a regression case."""
    if name in REDUCED_CASES:
        from porodolfinx.reduced1d import solve_reduced

        sol = solve_reduced(case_config(name), progress=False)
        fields = dict(xi=sol.xi, phi=sol.phi)
    else:
        from mpi4py import MPI

        from porodolfinx.run import solve_interval

        sol = solve_interval(case_config(name), comm or MPI.COMM_WORLD, progress=False)
        fields = dict(xi=sol.xi, phi=sol.phi, u_s=sol.u_s, u_f=sol.u_f)
    # a symmetric pulse has M_s = M_f = 0 up to round-off: pin momenta only where they are physical
    keys = ("E", "M_s", "M_f") if case_config(name).muscle.kind == "travelling" else ("E",)
    series = {key: sol.timeseries[key] for key in keys}
    return sol.x, sol.t, fields, series


def sneeze_reference() -> None:
    """The coarse sneeze of tests/test_sneeze.py: its pinned time series."""
    import tempfile

    from porodolfinx.sneeze import run_sneeze
    sys.path.insert(0, str(HERE.parent))
    from helpers import SNEEZE_PINNED as PINNED
    from helpers import coarse_sneeze

    with tempfile.TemporaryDirectory() as tmp:
        series = run_sneeze(coarse_sneeze(), tmp, progress=False, plots=False).series
    np.savez(HERE / "sneeze_coarse.npz", t=series["t"], **{key: series[key] for key in PINNED})
    print("wrote sneeze_coarse.npz")


def main():
    for name in (*REDUCED_CASES, *FEM_CASES):
        x, t, fields, series = solve(name)
        np.savez(HERE / f"{name}.npz", x=x, t=t, **fields, **series)
        print(f"wrote {name}.npz")
    sneeze_reference()


if __name__ == "__main__":
    main()
