"""Regenerate the reduced-solver regression data (tests/test_regression.py).

    /usr/bin/python3 tests/data/regenerate_reduced.py     (from the repository root)

Run only when a change of results is intended and explained in the commit message.
"""

from pathlib import Path

import numpy as np

from porodolfinx.config import Config
from porodolfinx.reduced1d import solve_reduced

HERE = Path(__file__).parent
CASES = {
    "reduced_pulse_compressible": dict(model=dict(kind="compressible_matrix"), muscle=dict(kind="pulse")),
    "reduced_pulse_incompressible": dict(model=dict(kind="doubly_incompressible"), muscle=dict(kind="pulse")),
    "reduced_wave_incompressible": dict(model=dict(kind="doubly_incompressible"),
                                        muscle=dict(kind="travelling", S0=0.1, U=1.0)),
}
COARSE = dict(domain=dict(cells=64), time=dict(t_end=5.0), output=dict(interval=0.5),
              reduced=dict(derivative="spectral", integrator="DOP853", rtol=1e-10, atol=1e-12))


def case_config(name: str) -> Config:
    return Config().replace(**COARSE, **CASES[name])


def main():
    for name in CASES:
        sol = solve_reduced(case_config(name), progress=False)
        ts = sol.timeseries
        np.savez(HERE / f"{name}.npz", x=sol.x, t=sol.t, xi=sol.xi, phi=sol.phi, M_s=ts["M_s"], M_f=ts["M_f"],
                 E=ts["E"])
        print(f"wrote {name}.npz")


if __name__ == "__main__":
    main()
