"""Boundary conditions on tagged facets: no slip, free slip and an open boundary in a 2D box
with a Gaussian muscle patch (fibres at 30 degrees)."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.boundary import BoundaryCondition, BoundaryError, BoundarySetup
from porodolfinx.config import Config
from porodolfinx.forms import Fields
from porodolfinx.timestepping import TimeStepper

MARKERS = {"left": 1, "right": 2, "bottom": 3, "top": 4}
L, WIDTH, T_END = 1.0, 2.0, 0.4


def tagged_box(comm, n):
    msh = mesh.create_rectangle(comm, [[-L, 0.0], [L, WIDTH]], [n, n], mesh.CellType.triangle)
    where = {"left": lambda x: np.isclose(x[0], -L), "right": lambda x: np.isclose(x[0], L),
             "bottom": lambda x: np.isclose(x[1], 0.0), "top": lambda x: np.isclose(x[1], WIDTH)}
    facets = [mesh.locate_entities_boundary(msh, 1, test) for test in where.values()]
    values = [np.full(len(f), MARKERS[name], dtype=np.int32) for name, f in zip(where, facets)]
    facets, values = np.concatenate(facets), np.concatenate(values)
    order = np.argsort(facets)
    return msh, mesh.meshtags(msh, 1, facets[order], values[order])


def run_box(comm, n, conditions, pin):
    dt = 0.8 / n
    cfg = Config().replace(model=dict(kind="doubly_incompressible"),
                           muscle=dict(kind="patch", S0=0.1, W=0.4, T=1.0, fibre_angle=30.0),
                           domain=dict(L=L, width=WIDTH, dim=2), time=dict(t_end=T_END, dt=dt),
                           output=dict(interval=T_END))
    msh, tags = tagged_box(comm, n)
    stepper = TimeStepper(cfg, msh, pin_point=[-L, 0.0] if pin else None,
                          boundary=BoundarySetup(tags, MARKERS, tuple(conditions)))
    f = Fields.of(stepper.w)
    g = stepper.model.porosity(f)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)
    solid = fem.form((1 - g) * stepper.model.dx)
    top_flux = fem.form(ufl.dot(g * f.u_f + (1 - g) * f.u_s, ufl.FacetNormal(msh)) * ds(MARKERS["top"]))

    def integral(form):
        return comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    E0, solid0 = stepper.diagnostics()["E"], integral(solid)
    work = outflow = 0.0
    flux_old = 0.0
    for _ in range(int(round(T_END / dt))):
        stepper.step()
        dissipation, power = stepper.midpoint_rates()
        work += dt * (power - dissipation)
        flux = integral(top_flux)
        outflow += 0.5 * dt * (flux + flux_old)
        flux_old = flux
    end = stepper.diagnostics()
    return dict(energy_residual=(end["E"] - E0 - work) / work, solid_drift=(integral(solid) - solid0) / solid0,
                outflow=outflow, gross=end["M_gross"])


@pytest.mark.parametrize("kind", ["no_slip", "free_slip"])
def test_closed_box_balances_energy_and_keeps_the_solid(kind, comm):
    """Walls do no work: E(t) - E(0) = muscle work - dissipation, to the time-discretisation error
    (measured 4.3e-5 no slip, 3.4e-5 free slip at n = 8); the solid volume is kept (8e-8)."""
    walls = [BoundaryCondition(m, phase, kind) for m in MARKERS for phase in ("fluid", "solid")]
    result = run_box(comm, 8, walls, pin=True)
    assert result["gross"] > 1e-3
    assert abs(result["energy_residual"]) < 1e-4
    assert abs(result["solid_drift"]) < 1e-6


def test_open_top_lets_no_net_volume_out(comm):
    """With the top open (mu = 0) the mixture may cross it, but incompressibility keeps the net
    outflow at zero up to the discretisation: measured 2.1e-4 (n = 8) and 1.1e-4 (n = 16)."""
    conditions = [BoundaryCondition(m, phase, "free_slip") for m in ("left", "right", "bottom")
                  for phase in ("fluid", "solid")]
    conditions += [BoundaryCondition("top", "fluid", "open"), BoundaryCondition("top", "solid", "free_slip")]
    coarse, fine = (run_box(comm, n, conditions, pin=False) for n in (8, 16))
    assert abs(coarse["outflow"]) < 1e-2 * coarse["gross"]
    assert abs(fine["outflow"]) < 0.65 * abs(coarse["outflow"])


def test_unknown_marker_and_open_solid_are_refused():
    with pytest.raises(BoundaryError, match="marker = 'lid': unknown facet marker"):
        BoundarySetup(None, MARKERS, (BoundaryCondition("lid", "fluid", "no_slip"),))
    with pytest.raises(BoundaryError, match="kind 'open' is for the fluid phase only"):
        BoundaryCondition("top", "solid", "open")
    with pytest.raises(BoundaryError, match="kind = 'slippery'"):
        BoundaryCondition("top", "fluid", "slippery")
