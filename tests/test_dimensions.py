"""One code path in every dimension: a periodic quadrilateral strip with data independent of
y reproduces the 1D solution (tensor-product elements contain it exactly). Triangles and
3D hexahedra are in benchmarks/dimension_check.py (minutes, not seconds)."""

import numpy as np
import pytest

from porodolfinx.config import Config
from porodolfinx.run import solve_interval

WAVES = {"compressible_matrix": dict(kind="travelling", S0=0.05, U=0.5),
         "doubly_incompressible": dict(kind="travelling", S0=0.1, U=1.0)}


@pytest.mark.parametrize("model", ["compressible_matrix", "doubly_incompressible"])
def test_quadrilateral_strip_reproduces_1d(model, comm):
    base = Config().replace(model=dict(kind=model, shear=0.0), muscle=WAVES[model], domain=dict(cells=16),
                            time=dict(t_end=1.0, dt=0.1), output=dict(interval=0.5))
    one = solve_interval(base, comm, progress=False)
    two = solve_interval(base.replace(domain=dict(dim=2, cell="tensor")), comm, progress=False)
    for key in ("M_s", "M_f", "E", "muscle_power"):
        scale = np.abs(one.timeseries[key]).max()
        assert scale > 0
        assert np.abs(two.timeseries[key] - one.timeseries[key]).max() <= 1e-8 * scale, key
    if comm.rank == 0:
        assert np.abs(two.xi - one.xi).max() <= 1e-8 * np.abs(one.xi).max()
        assert np.abs(two.u_f - one.u_f).max() <= 1e-8 * np.abs(one.u_f).max()


def test_shear_changes_the_strip_but_not_the_1d_model(comm):
    """With shear > 0 a uniaxially strained strip is stiffer than the 1D model (no hidden 1D special case)."""
    base = Config().replace(model=dict(kind="doubly_incompressible", shear=0.5), muscle=WAVES["doubly_incompressible"],
                            domain=dict(cells=16), time=dict(t_end=1.0, dt=0.1), output=dict(interval=0.5))
    one = solve_interval(base, comm, progress=False)
    one_no_shear = solve_interval(base.replace(model=dict(shear=0.0)), comm, progress=False)
    two = solve_interval(base.replace(domain=dict(dim=2, cell="tensor")), comm, progress=False)
    if comm.rank == 0:
        assert np.abs(one.xi - one_no_shear.xi).max() <= 1e-12 * np.abs(one.xi).max()  # tr(b_iso) - 1 = 0 in 1D
        assert np.abs(two.xi - one.xi).max() > 1e-3 * np.abs(one.xi).max()


def test_2d_patch_conserves_momentum_and_closes_the_energy_balance(comm):
    """Genuinely 2D: a Gaussian muscle patch with fibres at 45 degrees on a periodic square.

    Momentum (both components) is exact; the energy balance closes to 1e-4 of the muscle
    work (its convergence in 2D is not yet established at these short times: see README)."""
    residuals = []
    for cells, dt in ((8, 0.2), (16, 0.1)):
        cfg = Config().replace(model=dict(kind="doubly_incompressible"),
                               muscle=dict(kind="patch", S0=0.1, W=0.5, T=1.0, fibre_angle=45.0),
                               domain=dict(L=2.0, cells=cells, dim=2, cell="simplex", width=4.0, cross_cells=cells),
                               time=dict(t_end=0.4, dt=dt), output=dict(interval=0.2))
        ts = solve_interval(cfg, comm, progress=False).timeseries
        gross = ts["M_gross"].max()
        assert gross > 1e-4
        for key in ("M", "M_1"):  # both components of the total momentum
            assert np.abs(ts[key]).max() <= 1e-10 * gross, key
        residuals.append(np.abs(ts["energy_residual"]).max() / ts["work_muscle"].max())
    assert max(residuals) < 1e-4, residuals
