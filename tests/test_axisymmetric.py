"""Axisymmetric coordinates (r, z) (porodolfinx.coordinates), verified independently of the weak
form: cylindrical strong-form manufactured solutions (tests/strong_form_axisymmetric.py), states
that the equations keep exactly (a uniform dilation at rest, a rigid axial translation), the
energy balance of a closed cylinder, and 2 ranks against serial.

Mutants tried (each on a broken copy of porodolfinx/coordinates.py), and the tests they fail:
- the hoop term of the vector gradient dropped (v_r / r -> 0: no hoop strain in div u, J, b, g):
  both manufactured orders, both dilations at rest and the energy balance (residual -8e-4 at
  both dt, the solid volume drifting 2e-4);
- r instead of 2 pi r in the volume measure: both manufactured orders (orders near 0: the source,
  weighted 2 pi r here, no longer matches);
- the convective tensor with u_r u_r in its hoop slot: the doubly incompressible manufactured
  orders and the energy balance (its residual no longer falls with dt).
"""

import math

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from helpers import observed_orders
from mpi4py import MPI
from strong_form_axisymmetric import (AxisymmetricBox, AxisymmetricSolution, AxisymmetricStrongForcing, NoSource,
                                      StaticSolution, TranslationSolution)

from porodolfinx.boundary import Axis, Boundary, NoSlip
from porodolfinx.config import Config, ConfigError, config_from_dict
from porodolfinx.coordinates import Axisymmetric, CoordinatesError
from porodolfinx.forms import Fields
from porodolfinx.manufactured import run_manufactured
from porodolfinx.muscle import LabelMuscle
from porodolfinx.timestepping import TimeStepper

COMM = MPI.COMM_WORLD
FIBRE = [math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.7]  # (r, z, theta): hoop stress too


def config(kind: str, dt: float, steps: int, muscle: bool = True) -> Config:
    return config_from_dict({
        "model": {"kind": kind, "K": 1.0, "g0": 0.5, "coordinates": "axisymmetric"},
        "muscle": ({"kind": "patch", "S0": 0.2, "W": 0.3, "T": 1.0, "fibre": FIBRE} if muscle else {"kind": "none"}),
        "domain": {"dim": 2}, "time": {"t_end": dt * steps, "dt": dt}, "output": {"interval": dt * steps},
        "solver": {"linear_solver": "mumps", "atol": 1e-11, "rtol": 1e-11}}, Config)


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_cylindrical_strong_form_source_converges_at_the_design_orders(kind):
    """(r, z) in [0, 1]^2, the axis one side, 8/16/32 cells, a muscle patch on the axis whose fibre
    has a hoop component: labels >= 2.7, multiplier >= 1.7, velocities >= 1.7 (16 to 32 cells; the
    design orders 3, 2, 2), as in Cartesian coordinates (test_strong_form_mms.py): the axisymmetric
    weak form is consistent with the cylindrical strong form, hoop terms included. Measured
    (serial): doubly incompressible labels 2.99, 2.99, u_f 2.13, 2.03, u_s 2.16, 2.39, mu 2.28,
    2.04; compressible matrix labels 2.99, 2.99, u_f 1.54, 1.82, u_s 2.23, 2.10, p 1.95, 1.98."""
    solution = AxisymmetricSolution(omega=2.0, speed=2.0)
    levels = (8, 16, 32)
    runs = [run_manufactured(config(kind, 0.0025, 4), n, 4, solution, COMM, forcing=AxisymmetricStrongForcing,
                             box=AxisymmetricBox) for n in levels]
    h = [1.0 / n for n in levels]
    errors = {field: [r.errors[field] for r in runs] for field in runs[0].errors}
    if COMM.rank == 0:
        print(kind, {field: observed_orders(h, e).round(2).tolist() for field, e in errors.items()},
              {field: np.format_float_scientific(e[-1], 2) for field, e in errors.items()})
    for field, least in (("xi", 2.7), ("phi", 2.7), ("lam", 1.7)):
        orders = observed_orders(h, errors[field])
        assert orders.min() >= least, (field, orders)
    for field in ("u_f", "u_s"):
        orders = observed_orders(h[1:], errors[field][1:])
        assert orders.min() >= 1.7, (field, orders)


@pytest.mark.fast
@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_uniform_dilation_stays_at_rest(kind):
    """A body of revolution dilated uniformly (X = x / 1.25: every stretch, the hoop one R / r
    included, 0.8) is in equilibrium: its stress is isotropic and uniform. Held at its boundary
    values, it stays at rest to round-off (velocities and label errors <= 1e-10). Without the hoop
    stretch (sigma_tt != sigma_rr) it moves: velocities of order 1e-2."""
    shrink = 1 / 1.25 - 1
    solution = StaticSolution(lambda x: shrink * ufl.as_vector([x[0], x[1]]))
    run = run_manufactured(config(kind, 0.05, 3, muscle=False), 4, 3, solution, COMM, forcing=NoSource,
                           box=AxisymmetricBox)
    for field in ("xi", "phi", "u_f", "u_s"):
        assert run.errors[field] <= 1e-10, (field, run.errors)


@pytest.mark.fast
@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_rigid_axial_translation_is_exact(kind):
    """Both phases translating along the axis at one speed (labels X = x - U t e_z) solve the
    unforced equations; the scheme reproduces them to round-off (every L2 error <= 1e-10)."""
    run = run_manufactured(config(kind, 0.05, 4, muscle=False), 4, 4, TranslationSolution(speed=0.3), COMM,
                           forcing=NoSource, box=AxisymmetricBox)
    for field in ("xi", "phi", "u_f", "u_s"):
        assert run.errors[field] <= 1e-10, (field, run.errors)


CYLINDER = {"axis": 1, "wall": 2, "bottom": 3, "top": 4}
RADIUS, HEIGHT, T_END = 1.0, 2.0, 0.4


def closed_cylinder(n: int, dt: float, comm) -> TimeStepper:
    """The cylinder r < 1, 0 < z < 2 in (r, z), the axis and no-slip walls, a muscle patch on the axis."""
    cfg = Config().replace(model=dict(kind="doubly_incompressible", coordinates="axisymmetric"),
                           muscle=dict(kind="patch", S0=0.1, W=0.4, T=1.0, fibre=FIBRE),
                           domain=dict(L=RADIUS, width=HEIGHT, dim=2), time=dict(t_end=T_END, dt=dt),
                           output=dict(interval=T_END))
    msh = mesh.create_rectangle(comm, [[0.0, 0.0], [RADIUS, HEIGHT]], [n, 2 * n], mesh.CellType.triangle)
    where = {"axis": lambda x: np.isclose(x[0], 0.0), "wall": lambda x: np.isclose(x[0], RADIUS),
             "bottom": lambda x: np.isclose(x[1], 0.0), "top": lambda x: np.isclose(x[1], HEIGHT)}
    facets = [mesh.locate_entities_boundary(msh, 1, test) for test in where.values()]
    values = np.concatenate([np.full(len(f), CYLINDER[name], dtype=np.int32) for name, f in zip(where, facets)])
    facets = np.concatenate(facets)
    order = np.argsort(facets)
    tags = mesh.meshtags(msh, 1, facets[order], values[order])
    conditions = [Axis("axis")] + [NoSlip(name) for name in ("wall", "bottom", "top")]
    return TimeStepper(cfg, msh, pin_point=[RADIUS, 0.0], boundary=Boundary(msh, tags, CYLINDER, conditions),
                       muscle=LabelMuscle(cfg.muscle, cfg.domain, msh))


def energy_residual(dt: float, comm) -> dict:
    stepper = closed_cylinder(6, dt, comm)
    f = Fields.of(stepper.w)
    solid = fem.form((1 - stepper.model.porosity(f)) * stepper.model.dx)
    solid0 = stepper.integral(solid)
    E0 = stepper.diagnostics()["E"]
    work = 0.0
    for _ in range(int(round(T_END / dt))):
        stepper.step()
        dissipation, power = stepper.step_rates()
        work += dt * (power - dissipation)
    end = stepper.diagnostics()
    on_axis = 0.0
    for field in ("xi", "phi", "u_f", "u_s"):  # the radial component on the axis
        space, dofs = stepper.collapsed[field]
        points = space.tabulate_dof_coordinates()
        radial = np.asarray(dofs).reshape(-1, 2)[np.isclose(points[:, 0], 0.0), 0]
        on_axis = max(on_axis, float(np.abs(stepper.w.x.array[radial]).max(initial=0.0)))
    return dict(residual=(end["E"] - E0 - work) / abs(work), solid_drift=(stepper.integral(solid) - solid0) / solid0,
                gross=end["M_gross"], axial=end["M_1"], radial=end["M"], on_axis=comm.allreduce(on_axis, op=MPI.MAX))


def test_closed_cylinder_energy_balance_second_order_in_dt():
    """A closed cylinder, its muscle (hoop component included) contracting: E(t) - E(0) = muscle
    work - dissipation to O(dt^2) (the residual falls at least 3.5 times as dt halves), the solid
    volume 2 pi int (1 - g) r dr dz kept to 1e-7, the radial momentum of the body of revolution
    identically zero, and on the axis u_r = xi_r = phi_r = 0 exactly (the Axis condition; without
    it the hoop energy holds them near 0 only, 5e-3 to 1e-2 here, and the energy residual no longer
    falls with dt)."""
    coarse, fine = (energy_residual(dt, COMM) for dt in (0.1, 0.05))
    if COMM.rank == 0:
        print({k: (coarse[k], fine[k]) for k in coarse})
    assert fine["gross"] > 1e-3
    assert abs(coarse["residual"]) / abs(fine["residual"]) >= 3.5, (coarse, fine)
    assert abs(fine["solid_drift"]) <= 1e-7
    assert fine["radial"] == 0.0
    assert fine["on_axis"] == 0.0


@pytest.mark.fast
def test_two_ranks_equal_serial():
    """Under mpirun -n 2: the axisymmetric manufactured run on 2 ranks equals the serial one (on
    COMM_SELF) to 1e-10 in every field, dof by dof (sorted by coordinates). In a serial session
    the two runs are the same: nothing to compare, and the test says so by skipping."""
    if COMM.size == 1:
        pytest.skip("compares 2 ranks with serial: runs under mpirun -n 2")
    cfg = config("doubly_incompressible", 0.0025, 2)
    solution = AxisymmetricSolution(omega=2.0, speed=2.0)
    runs = [run_manufactured(cfg, 6, 2, solution, comm, forcing=AxisymmetricStrongForcing, box=AxisymmetricBox)
            for comm in (COMM, MPI.COMM_SELF)]
    for name, values in runs[0].fields.items():
        scale = max(np.abs(values).max(), 1e-300)
        assert np.abs(values - runs[1].fields[name]).max() <= 1e-10 * scale, name


@pytest.mark.fast
def test_axisymmetric_refuses_meshes_and_boxes_it_cannot_model():
    """A mesh reaching r < 0, a 3D mesh and the `run` box are refused, each naming what is allowed."""
    msh = mesh.create_rectangle(COMM, [[-1.0, 0.0], [1.0, 1.0]], [2, 2], mesh.CellType.triangle)
    with pytest.raises(CoordinatesError, match="r >= 0"):
        Axisymmetric(msh).check_mesh()
    cube = mesh.create_unit_cube(COMM, 1, 1, 1)
    with pytest.raises(CoordinatesError, match="2D mesh"):
        Axisymmetric(cube)
    with pytest.raises(ConfigError, match="dim = 2"):
        Config().replace(model=dict(coordinates="axisymmetric"), domain=dict(dim=3))
    from porodolfinx.run import solve_interval
    with pytest.raises(ConfigError, match="has no axis"):
        solve_interval(Config().replace(model=dict(coordinates="axisymmetric"), domain=dict(dim=2)), COMM)
