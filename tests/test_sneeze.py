"""The coarse sneeze (size_factor 3, dt 20 s, the whole 600 s protocol): invariants,
physics and a regression against stored time series."""

import numpy as np
import pytest

from porodolfinx.sneeze import run_sneeze
from porodolfinx.sneeze_config import SneezeConfig
from conftest import REPO

COARSE = SneezeConfig().replace(mesh=dict(size_factor=3.0), time=dict(dt=20.0), output=dict(interval=60.0))
REFERENCE = REPO / "tests" / "data" / "sneeze_coarse.npz"  # regenerate: /usr/bin/python3 tests/data/regenerate.py
PINNED = ("expelled_volume", "sponge_volume", "E", "water_left_sponge")


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    from mpi4py import MPI

    path = MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("sneeze")) if MPI.COMM_WORLD.rank == 0 else None)
    return run_sneeze(COARSE, path, MPI.COMM_WORLD, progress=False, plots=False)


def test_contraction_expels_water_and_recovers(coarse):
    s = coarse.series
    assert coarse.completed, coarse.message
    p = COARSE.protocol
    canal_end = p.osculum_contraction_s + p.inflation_s + p.canal_contraction_s
    k = int(np.argmin(np.abs(s["t"] - canal_end)))
    shrink = s["sponge_volume"][0] - s["sponge_volume"]
    assert shrink[k] > 0.02 * s["sponge_volume"][0]  # the body shrinks by > 2 % in the canal contraction
    assert s["water_left_sponge"][k] > 0.5 * shrink[k]  # the water leaves it
    # recovery: back toward the rest volume
    assert abs(shrink[-1]) < 0.1 * shrink[k]
    assert abs(s["water_left_sponge"][-1]) < 0.2 * s["water_left_sponge"][k]


def test_solid_volume_and_net_outflow(coarse):
    """Solid volume int (1-g): kept to the quadrature accuracy of the material fields on this
    coarse mesh (measured 1.0e-3 relative; see the issue notes); the net outflow through the
    open top is zero up to discretisation (the mixture is incompressible)."""
    s = coarse.series
    drift = np.abs(s["solid_volume"] - s["solid_volume"][0]).max() / s["solid_volume"][0]
    assert drift < 2e-3
    shrink = np.abs(s["sponge_volume"][0] - s["sponge_volume"]).max()
    assert np.abs(s["outflow_volume"]).max() < 0.5 * shrink


def test_zero_activation_stays_at_rest(tmp_path_factory):
    from mpi4py import MPI

    path = MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("rest")) if MPI.COMM_WORLD.rank == 0 else None)
    quiet = COARSE.replace(protocol=dict(osculum_amplitude=0.0, wall_amplitude=0.0), time=dict(t_end=120.0))
    s = run_sneeze(quiet, path, MPI.COMM_WORLD, progress=False, plots=False).series
    tiny = np.finfo(float).eps
    assert np.abs(s["E"]).max() <= tiny * 1e-6  # J; the deformed state has E ~ 1e-12 J
    assert np.abs(s["expelled_volume"]).max() <= tiny
    assert np.abs(s["sponge_volume"] - s["sponge_volume"][0]).max() <= 10 * tiny * s["sponge_volume"][0]


def test_regression_against_stored_series(coarse):
    stored = np.load(REFERENCE)
    s = coarse.series
    assert np.allclose(stored["t"], s["t"], rtol=0, atol=1e-9)
    for key in PINNED:
        scale = np.abs(stored[key]).max()
        assert np.abs(s[key] - stored[key]).max() <= 1e-6 * scale, key
