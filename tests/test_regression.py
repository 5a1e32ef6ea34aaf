"""Regression: coarse outputs of the 1D solvers against stored values.

The tolerance (1e-8 relative) is far below the discretisation error of these coarse
runs (1e-3 to 1e-2), so any change of results is noticed and must be explained.
Regenerate with ``/usr/bin/python3 tests/data/regenerate.py``. The FEniCSx cases
run distributed under ``mpirun -n 2`` and must still match the serial data.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "data"))
from regenerate import FEM_CASES, HERE, REDUCED_CASES, solve  # noqa: E402

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

RTOL = 1e-8


@pytest.mark.parametrize("name", [*REDUCED_CASES, *FEM_CASES])
def test_reproduces_stored_outputs(name, comm):
    x, t, fields, series = solve(name, comm)
    if comm.rank != 0:  # FEniCSx profiles are gathered on rank 0
        return
    stored = np.load(HERE / f"{name}.npz")
    # the same points to round-off (OpenBLAS's dgemm in the push-forward rounds by block shape)
    assert np.abs(x - stored["x"]).max() <= 8 * np.finfo(float).eps * np.abs(stored["x"]).max()
    assert np.allclose(t, stored["t"], rtol=0, atol=1e-14)
    for key, new in {**fields, **series}.items():
        scale = np.abs(stored[key]).max()
        assert scale > 0, key
        assert np.abs(new - stored[key]).max() <= RTOL * scale, key
