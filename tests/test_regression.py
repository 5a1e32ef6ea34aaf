"""Regression: coarse reduced-solver outputs against stored values.

The tolerance (1e-8 relative) is far below the discretisation error of these coarse
runs (about 1e-3 at 64 points), so any change of results is noticed and must be
explained. Regenerate with ``/usr/bin/python3 tests/data/regenerate_reduced.py``.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from porodolfinx.reduced1d import solve_reduced

sys.path.insert(0, str(Path(__file__).parent / "data"))
from regenerate_reduced import CASES, HERE, case_config  # noqa: E402

RTOL = 1e-8


@pytest.mark.parametrize("name", CASES)
def test_reduced_solver_reproduces_stored_outputs(name):
    stored = np.load(HERE / f"{name}.npz")
    sol = solve_reduced(case_config(name), progress=False)
    assert np.array_equal(sol.x, stored["x"]) and np.allclose(sol.t, stored["t"], rtol=0, atol=1e-14)
    for key, new in (("xi", sol.xi), ("phi", sol.phi), ("M_s", sol.timeseries["M_s"]),
                     ("M_f", sol.timeseries["M_f"]), ("E", sol.timeseries["E"])):
        scale = np.abs(stored[key]).max()
        assert scale > 0, key
        assert np.abs(new - stored[key]).max() <= RTOL * scale, key
