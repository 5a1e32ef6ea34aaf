"""The block preconditioner (porodolfinx.preconditioner): same solution as MUMPS, bounded
Krylov counts on two mesh levels, convergence failures reported with the KSP reason, and
manufactured-solution orders in h and dt (serial and under mpirun -n 2)."""

import contextlib
import os
import sys

import numpy as np
import pytest
from helpers import REPO, cut_against_full, observed_orders
from mpi4py import MPI
from petsc4py import PETSc

from porodolfinx.config import Config, config_from_dict
from porodolfinx.interval import interval_stepper
from porodolfinx.layout import LAYOUT
from porodolfinx.manufactured import ManufacturedSolution, difference_norms, run_manufactured
from porodolfinx.timestepping import SolverError

COMM = MPI.COMM_WORLD
# mean Krylov iterations per Newton step at relative tolerance 1e-8, with room above
# the measured counts (2D 9.5-12, 3D 11.8-15 on 1 and 2 ranks; 2D 10-16, 3D 20-26 before the
# translation correction and the 2D label changes; benchmarks/results/preconditioner.md)
KRYLOV_BOUND = {2: 22, 3: 32}


def box_config(kind: str, dim: int, cells: int, solver: str, dt: float = 0.05, steps: int = 2, **solver_options):
    return config_from_dict({
        "model": {"kind": kind, "K": 1.0, "g0": 0.5},
        "muscle": {"kind": "patch", "S0": 0.3, "W": 0.25, "T": 1.0},
        "domain": {"dim": dim, "L": 0.5, "cells": cells, "cross_cells": cells, "width": 1.0},
        "time": {"t_end": steps * dt, "dt": dt}, "output": {"interval": steps * dt},
        "solver": {"linear_solver": solver, "atol": 1e-10, "rtol": 1e-11, **solver_options}}, Config)


@contextlib.contextmanager
def petsc_options(values: dict):
    """The PETSc options ``values`` set in the global database for the block, removed afterwards."""
    options = PETSc.Options()
    for key, value in values.items():
        options.setValue(key, value)
    try:
        yield
    finally:
        for key in values:
            options.delValue(key)


def advance(cfg, steps: int = 2):
    stepper = interval_stepper(cfg, COMM)
    for _ in range(steps):
        stepper.step()
    return stepper


def state_difference(a, b) -> tuple[float, float]:
    """(max |b|, max |a - b|) over every dof of both steppers (the partitions may differ)."""
    pairs = [(a.gathered(name), b.gathered(name)) for name in LAYOUT.names]
    return max(np.abs(y).max() for _, y in pairs), max(np.abs(x - y).max() for x, y in pairs)


@pytest.mark.parametrize("dim, levels", [(2, (8, 16)), (3, (3, 4))])
def test_block_matches_mumps_with_bounded_iterations(dim, levels):
    for cells in levels:
        block = advance(box_config("doubly_incompressible", dim, cells, "block"))
        direct = advance(box_config("doubly_incompressible", dim, cells, "mumps"))
        scale, difference = state_difference(block, direct)
        # both Newton iterations stop at residual 1e-10; the linear solves at 1e-8 relative
        assert difference <= 1e-7 * scale, (cells, difference, scale)
        counts = block.linear_iterations
        assert np.mean(counts) <= KRYLOV_BOUND[dim], (cells, counts)
        assert direct.linear_iterations == [1] * len(direct.linear_iterations)


def walled_box_benchmark():
    """benchmarks/preconditioner.py, whose dt_walls cases the walled-box test runs."""
    sys.path.insert(0, os.path.join(REPO, "benchmarks"))
    import preconditioner

    return preconditioner


@pytest.mark.parametrize("scheme", ["midpoint", "bdf2"])
def test_krylov_counts_do_not_grow_with_dt_in_a_walled_box(scheme):
    """Quasi-static steps (dt = 1e4 elastic times, the sneeze's regime) take no more Krylov
    iterations per Newton iteration than dynamic ones (dt = 1e-2) in a box with walls, as the
    sneeze's bath has: measured 9.8 against 10.0 (midpoint) and 11.3 against 9.8 (BDF2) serial,
    9.3 against 10.0 and 11.1 against 10.0 on 2 ranks (every solve to 1e-8 with no absolute
    floor: 12.3 against 14.8 and 19.0 against 14.5, benchmarks/results/preconditioner_walls.md).
    Bug it catches: the velocity block of P without the labels' linearised update (its elastic
    stiffness theta^2/c C, which dominates at large dt): 300 iterations at dt = 1e4, measured.
    (That update 10 times too small gives 15.0 against 9.8 with BDF2, just caught, and passes with
    the midpoint rule.)"""
    from porodolfinx.column import ColumnBox
    from porodolfinx.driver import Driver

    benchmark = walled_box_benchmark()
    means = {}
    for dt in (1e-2, 1e4):
        # the benchmark's own case (the unit cube, 4 cells, fixed walls); not through its run_case, so
        # the Krylov solves keep their default floor at 1 % of the Newton tolerance
        spec = dict(benchmark.BASE, dim=3, level=4, solver="block", steps=2, sweep="dt_walls", scheme=scheme, dt=dt)
        result = Driver(ColumnBox(benchmark.case_config(spec)), COMM, progress=False).run()
        assert result.completed, result.message
        its = result.stepper.linear_iterations
        means[dt] = sum(its) / len(its)
    assert means[1e4] <= 1.5 * means[1e-2] and max(means.values()) <= KRYLOV_BOUND[3], means


def test_quasi_static_krylov_counts_do_not_grow_with_the_mesh_in_2d():
    """At dt = 1e4 elastic times (the sneeze's regime) the walled 2D box of the benchmark (BDF2,
    2 steps, the Krylov solve's default floor at 0.3 of Newton's atol) takes as many Krylov
    iterations per Newton iteration on 16 cells as on 8, within 25 %, and at most 10: measured
    5.5 and 6.1 serial, 5.9 and 6.4 on 2 ranks (every solve to 1e-8, the benchmark: 8.2, 9.2,
    and 11.1 on 32 cells). There a step moves the solid by about a cell, so the labels'
    transport of their own increment matters. Bugs it catches: the velocity split without the
    transported-label variable (the update delta xi = -lag H delta u_s, its transport left out:
    15.3 and 25.1 serial; the benchmark 23.6, 44.2 and 81.2 on 32 cells), and the labels'
    block solved by GMRES with ILU(0) instead of exactly (8.0 and 11.5: growth 1.44)."""
    from porodolfinx.column import ColumnBox
    from porodolfinx.driver import Driver

    benchmark = walled_box_benchmark()
    means = {}
    for level in (8, 16):
        spec = dict(benchmark.BASE, dim=2, level=level, solver="block", steps=2, sweep="dt_walls", scheme="bdf2",
                    dt=1e4)
        result = Driver(ColumnBox(benchmark.case_config(spec)), COMM, progress=False).run()
        assert result.completed, result.message
        its = result.stepper.linear_iterations
        means[level] = sum(its) / len(its)
    assert means[16] <= 1.25 * means[8] and max(means.values()) <= 10, means


@pytest.mark.parametrize("dim, level", [(2, 16), (3, 4)])
def test_quasi_static_krylov_counts_in_the_periodic_box(dim, level):
    """At dt = 1e4 elastic times the periodic box of the benchmark (BDF2, 2 steps, every Krylov
    solve to 1e-8 relative as the benchmark runs them), where nothing anchors the phases, takes
    at most 16 Krylov iterations per Newton iteration: measured 11.0 (2D) and 12.8 (3D) serial,
    11.5 and 12.6 on 2 ranks. Bug it catches: the velocity split without its correction on the
    constant translations (their common translation is resisted by inertia alone, whose weight
    falls as 1/dt, and one AMG cycle leaves most of its error): 73.5 and 268 serial (3D: 300, the
    limit, from the second solve on), 78.0 and 259 on 2 ranks."""
    from porodolfinx.driver import Driver
    from porodolfinx.interval import PeriodicBox

    benchmark = walled_box_benchmark()
    spec = dict(benchmark.BASE, dim=dim, level=level, solver="block", steps=2, sweep="dt_long", scheme="bdf2", dt=1e4)
    with petsc_options({"porodolfinx_newton_ksp_atol": 0.0}):
        result = Driver(PeriodicBox(benchmark.case_config(spec)), COMM, progress=False).run()
    assert result.completed, result.message
    its = result.stepper.linear_iterations
    assert sum(its) / len(its) <= 16, its


# every block of the preconditioner solved exactly but the multiplier's: what is left is its Schur
# approximation (and the 3D labels' elimination, exact with the transported-label variable)
EXACT_BLOCKS = {"fieldsplit_velocity_label_transport": "true", "fieldsplit_labels_ksp_type": "preonly",
                "fieldsplit_labels_pc_type": "lu", "fieldsplit_labels_pc_factor_mat_solver_type": "mumps",
                "fieldsplit_velocity_nodal_pc_type": "lu", "fieldsplit_velocity_nodal_pc_factor_mat_solver_type": "mumps"}


def test_schur_approximation_is_robust_to_friction_contrast():
    """The walled cube of benchmarks/preconditioner_contrast.py (4 cells; a layer and a ball with
    the friction C = 1e6 times the rest's; BDF2 at dt = 1e4, 2 steps), every block solved exactly
    but the multiplier's, takes at most 45 Krylov iterations per Newton iteration, and at most 4.5
    times the count at C = 1: measured 28.9 against 9.4 on 2 ranks. Bug it catches: the screened
    part's Laplacian weighted pointwise (``fieldsplit_mu_darcy_product false``): 300 on 2 ranks,
    every solve at the limit, where a continuous water velocity next to a jump of friction
    takes the high friction and the pointwise P1 Laplacian does not see it."""
    from porodolfinx.column import ColumnBox
    from porodolfinx.driver import Driver

    benchmark = walled_box_benchmark()
    means = {}
    for contrast in (1.0, 1e6):
        spec = dict(benchmark.BASE, dim=3, level=4, solver="block", steps=2, sweep="contrast_walls", scheme="bdf2",
                    dt=1e4, friction_contrast=contrast)
        cfg = benchmark.case_config(spec)
        options = {"porodolfinx_newton_" + key: value for key, value in EXACT_BLOCKS.items()}
        with petsc_options(dict(options, porodolfinx_newton_ksp_atol=0.0)):
            result = Driver(ColumnBox(cfg, benchmark.contrast_material(spec, cfg)), COMM, progress=False).run()
        assert result.completed, result.message
        its = result.stepper.linear_iterations
        means[contrast] = sum(its) / len(its)
    assert means[1e6] <= 45 and means[1e6] <= 4.5 * means[1.0], means


@pytest.mark.fast
@pytest.mark.parametrize("cell, degree, factor", [("interval", 2, 5 / 4), ("triangle", 2, 30 / 19),
                                                  ("tetrahedron", 2, 35 / 18), ("triangle", 1, 2.0)])
def test_lumping_factor_against_the_element_mass_by_hand(cell, degree, factor):
    """sum(M) / trace(M) of the reference Lagrange mass matrix, against the entries by hand: P2
    interval (4, 16, 4) / 30 on the diagonal; P2 triangle 1/30 at the vertices and 8/45 at the
    edges (of the area); P2 tetrahedron 1/70 and 8/105; P1 triangle 1/6 each (of the area)."""
    from porodolfinx.preconditioner import lumping_factor

    assert abs(lumping_factor(cell, degree) - factor) < 1e-12


def test_water_viscosity_keeps_krylov_counts_in_a_walled_box():
    """With the water's viscosity (mu_f = 1: at dt = 1e4 its Stokes operator dominates the inertia
    and the friction in the velocity block) quasi-static steps still take at most twice the Krylov
    iterations per Newton iteration of dynamic ones: the walled 3D box of the test above, BDF2, the
    Krylov solve to 1e-5 as the sneeze runs it. Measured 12.6 against 8.0 serial, 12.9 against 8.0
    on 2 ranks. Bug it catches: the multiplier's Schur approximation without its viscous part
    w M^-1 (the Cahouet-Chabard term of Stokes flow): 48.2 serial, 33.0 on 2 ranks at dt = 1e4,
    measured."""
    from porodolfinx.column import ColumnBox
    from porodolfinx.driver import Driver

    benchmark = walled_box_benchmark()
    means = {}
    for dt in (1e-2, 1e4):
        spec = dict(benchmark.BASE, dim=3, level=4, solver="block", steps=2, sweep=benchmark.VISCOSITY_SWEEP, scheme="bdf2",
                    dt=dt, viscosity=1.0)
        cfg = benchmark.case_config(spec).replace(solver=dict(linear_rtol=1e-5))
        result = Driver(ColumnBox(cfg), COMM, progress=False).run()
        assert result.completed, result.message
        its = result.stepper.linear_iterations
        means[dt] = sum(its) / len(its)
    assert means[1e4] <= 2.0 * means[1e-2], means


def test_block_matches_mumps_compressible_matrix():
    block = advance(box_config("compressible_matrix", 2, 8, "block"))
    direct = advance(box_config("compressible_matrix", 2, 8, "mumps"))
    scale, difference = state_difference(block, direct)
    assert difference <= 1e-7 * scale
    assert np.mean(block.linear_iterations) <= 40


def test_failed_krylov_solve_names_the_reason():
    with petsc_options({"porodolfinx_newton_ksp_max_it": 2}):  # an options-database override of the default
        stepper = interval_stepper(box_config("doubly_incompressible", 2, 8, "block"), COMM)
        before = stepper.w.x.array.copy()
        with pytest.raises(SolverError, match="DIVERGED_MAX_IT .* after 2 iterations"):
            stepper.step()
        assert np.array_equal(stepper.w.x.array, before)  # the state of the last good step is kept


@pytest.mark.fast
@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_matrices_hold_every_entry_of_their_forms(kind):
    """The Jacobian, P and the screened Schur part live on the constrained pattern cut to the
    component blocks their forms couple (porodolfinx.sparsity). Assembled again into the full
    pattern (dolfinx_mpc's) they must be equal entry by entry, on fewer entries (P: under 35 %,
    the Jacobian: under 60 %). Bug it catches: a mask that drops a block (e.g. P's u_f-u_s, the
    Jacobian's mu-u): PETSc then allocates the entries outside the cut pattern."""
    stepper = advance(box_config(kind, 2, 6, "block"), steps=1)
    block = stepper.block
    pairs = [(stepper.J, stepper.A, 0.6), (block.P_form, block.P, 0.35)]  # at the final state
    if block.doubly:
        pairs.append((block.screened_form, block.screened_full, 0.35))
    for form, cut, share in pairs:
        scale, difference, full_nonzeros = cut_against_full(stepper, form, cut)
        assert scale > 0 and difference <= 1e-14 * scale
        assert cut.getInfo()["nz_used"] < share * full_nonzeros
    assert stepper.pattern_growth == 0  # no entry fell outside the cut patterns


def test_kept_preconditioner_gives_the_same_steps():
    """``reuse_preconditioner``: the block preconditioner is kept across Newton iterations and
    steps, the Jacobian assembled afresh, so the steps are Newton's own (to the solver
    tolerances) with fewer preconditioner set-ups. Bug it catches: a kept preconditioner
    used as the operator (a stale Jacobian), or one never rebuilt after dt changes."""
    fresh = advance(box_config("doubly_incompressible", 2, 8, "block", steps=3), steps=3)
    kept = advance(box_config("doubly_incompressible", 2, 8, "block", steps=3, reuse_preconditioner=True), steps=3)
    scale, difference = state_difference(kept, fresh)
    assert difference <= 1e-7 * scale, (difference, scale)
    assert kept.preconditioner_updates < fresh.preconditioner_updates == fresh.jacobian_updates
    assert kept.jacobian_updates == fresh.jacobian_updates  # exact Newton: one Jacobian per iteration
    kept.set_dt(0.5 * float(kept.dt.value))
    updates = kept.preconditioner_updates
    kept.step()
    assert kept.preconditioner_updates == updates + 1


@pytest.mark.fast
def test_block_options_leave_no_global_options():
    interval_stepper(box_config("doubly_incompressible", 2, 8, "block"), COMM)
    assert not any(key.startswith("porodolfinx_") for key in PETSc.Options().getAll())


def mms_config(kind: str, dim: int, dt: float, steps: int, solver: str = "block") -> Config:
    return config_from_dict({
        "model": {"kind": kind, "K": 1.0, "g0": 0.5},
        "muscle": {"kind": "patch", "S0": 0.2, "W": 0.3, "T": 1.0},
        "domain": {"dim": dim}, "time": {"t_end": dt * steps, "dt": dt}, "output": {"interval": dt * steps},
        "solver": {"linear_solver": solver, "atol": 1e-11, "rtol": 1e-11}}, Config)


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_manufactured_solution_orders_in_h(kind):
    """Design orders in 2D: labels 3, multiplier 2, velocities 2 (no viscosity: no elliptic
    gain). At 4 cells the velocities are pre-asymptotic, so their order is taken from 8 to
    16 cells (measured 1.8-2.1; 2.0-3.0 on finer meshes, benchmarks/results/mms_convergence.md)."""
    solution = ManufacturedSolution(omega=2.0)
    levels = (4, 8, 16)
    runs = [run_manufactured(mms_config(kind, 2, 0.0025, 4), n, 4, solution, COMM) for n in levels]
    h = [1.0 / n for n in levels]
    for field, least in (("xi", 2.7), ("phi", 2.7), ("lam", 1.7)):
        orders = observed_orders(h, [r.errors[field] for r in runs])
        assert orders.min() >= least, (field, orders)
    for field in ("u_f", "u_s"):
        orders = observed_orders(h[1:], [r.errors[field] for r in runs[1:]])
        assert orders.min() >= 1.6, (field, orders)


def test_manufactured_solution_second_order_in_dt_and_block_equals_mumps():
    solution = ManufacturedSolution(omega=8.0)
    runs = [run_manufactured(mms_config("doubly_incompressible", 2, 0.16 / steps, steps), 6, steps, solution, COMM)
            for steps in (4, 8, 16)]
    differences = [difference_norms(a, b) for a, b in zip(runs, runs[1:])]
    for field in ("xi", "u_f", "u_s"):
        order = np.log2(differences[0][field] / differences[1][field])
        assert order >= 1.7, (field, order)  # 1.74 for u_s at 6 cells (2.0 on finer meshes: benchmark)
    direct = run_manufactured(mms_config("doubly_incompressible", 2, 0.04, 4, "mumps"), 6, 4, solution, COMM)
    agreement = difference_norms(runs[0], direct)
    scale = float(np.abs(direct.fields["u_s"]).max())
    assert max(agreement.values()) <= 1e-7 * max(scale, 1.0)


def test_manufactured_solution_3d_converges_with_block_solver():
    solution = ManufacturedSolution(omega=1.0)
    runs = [run_manufactured(mms_config("doubly_incompressible", 3, 0.0025, 2), n, 2, solution, COMM) for n in (2, 4)]
    for field in ("xi", "phi"):
        assert np.log2(runs[0].errors[field] / runs[1].errors[field]) >= 2.5, field
    assert np.mean(runs[1].linear_iterations) <= KRYLOV_BOUND[3]


def test_block_solver_example_is_valid():
    from helpers import REPO

    from porodolfinx.config import load_config

    cfg = load_config(f"{REPO}/examples/block_solver_3d.toml")
    assert cfg.solver.linear_solver == "block" and cfg.domain.dim == 3


def test_krylov_stopped_at_max_it_gives_an_inexact_newton_step():
    """The outer FGMRES capped at 4 iterations (it needs 7 for its 1e-8) stops at DIVERGED_MAX_IT
    with the residual reduced far below INEXACT_NEWTON_FORCING = 1e-2 of Newton's: Newton uses that
    update and converges in 4 and 3 iterations (instead of 3 and 3), to the MUMPS states within
    2.5e-10 of their size (2D box, two steps). Bug it catches: such a solve treated as a failure
    (Newton stops: DIVERGED_MAX_IT after 4 iterations, residual 6.3e-5); the 3D sneeze's closed
    ostia stopped a run that way with the Krylov residual at 1.3e-11 against the 1e-11 floor."""
    with petsc_options({"porodolfinx_newton_ksp_max_it": 4}):
        capped = advance(box_config("doubly_incompressible", 2, 8, "block"))
    direct = advance(box_config("doubly_incompressible", 2, 8, "mumps"))
    scale = np.abs(direct.w.x.array).max()
    assert np.abs(capped.w.x.array - direct.w.x.array).max() <= 1e-8 * scale


def test_krylov_solve_that_can_end_newton_goes_below_its_atol():
    """A Newton residual r whose Krylov target rtol r (1e-8 r) would land between the Krylov
    solve's absolute tolerance (LINEAR_ATOL_FRACTION atol) and Newton's atol is solved down to
    the absolute tolerance, so that the update ends Newton. The state of a converged step, its
    multiplier perturbed by a smooth periodic field that is zero at mu's pin (the residual is
    linear in it), sized so that rtol r is 0.35-0.95 atol: one Newton iteration each time, the
    Krylov residual at most 0.3 atol = 3e-11. Bug it catches: the relative target kept (at 0.85
    atol the Krylov residual is 3.2e-11; in the 3D sneeze such a solve left Newton at 1.4e-11
    against its 1e-11, costing one more iteration, Jacobian and preconditioner set-up)."""
    from porodolfinx.preconditioner import LINEAR_ATOL_FRACTION

    cfg = box_config("doubly_incompressible", 2, 8, "block")
    stepper = advance(cfg, steps=1)
    space, mu_dofs = stepper.collapsed["lam"]
    x, y = space.tabulate_dof_coordinates()[:, :2].T
    length = cfg.domain.L
    # periodic in x on [-L, L): the images of a node get the same value
    shape = np.cos(np.pi * x / length) + 0.3 * np.sin(2 * np.pi * x / length) * np.cos(2 * np.pi * y)
    (pin, owned_pins), = [bc.dof_indices() for bc in stepper.bcs]  # the box's one condition: mu's pin
    shape -= COMM.allreduce(shape[np.isin(mu_dofs, pin[:owned_pins])].sum())  # zero there
    converged = stepper.w.x.array.copy()

    def perturbed_residual(scale: float) -> float:
        stepper.w.x.array[:] = converged
        stepper.w.x.array[mu_dofs] += scale * shape
        return stepper.assemble_residual()

    unit = perturbed_residual(1.0)
    for share in np.linspace(0.35, 0.95, 7):  # of atol, the relative target rtol r
        residual = perturbed_residual(share * cfg.solver.atol / cfg.solver.linear_rtol / unit)
        assert LINEAR_ATOL_FRACTION * cfg.solver.atol < cfg.solver.linear_rtol * residual < cfg.solver.atol
        report = stepper.newton.solve()
        assert report.iterations == 1 and report.residual <= cfg.solver.atol, (share, report)
        assert stepper.ksp.getResidualNorm() <= LINEAR_ATOL_FRACTION * cfg.solver.atol, share


def test_krylov_solve_without_absolute_tolerance_stops_at_its_relative_one():
    """With ``ksp_atol 0`` (every solve to its relative tolerance, as benchmarks/preconditioner.py
    runs them) a box step's Krylov solves end at rtol in their usual 10-20 iterations. Bug it
    catches: the rule that takes a solve able to end Newton down to its absolute tolerance
    applied with that tolerance at 0, so that the solve went to ksp_max_it (300) every time and
    was passed as an inexact Newton update."""
    with petsc_options({"porodolfinx_newton_ksp_atol": 0.0}):
        stepper = advance(box_config("doubly_incompressible", 2, 8, "block"), steps=1)
    assert stepper.ksp.getTolerances()[1] == 0.0
    assert stepper.ksp.getConvergedReason() == PETSc.KSP.ConvergedReason.CONVERGED_RTOL
    assert 0 < max(stepper.linear_iterations) < 60, stepper.linear_iterations


@pytest.mark.parametrize("inner, expected", [
    ("fieldsplit_mu_laplace_", "inner solve porodolfinx_newton_fieldsplit_mu_laplace_ failed: KSP reason DIVERGED_MAX_IT"),
    ("fieldsplit_labels_", "inner solve porodolfinx_newton_fieldsplit_labels_ failed: KSP reason DIVERGED_MAX_IT"),
])
@pytest.mark.fast
def test_failed_inner_solve_is_reported(inner, expected):
    """An inner Krylov solve that cannot converge (one Jacobi-preconditioned CG iteration to
    1e-14; the 2D labels' default is an exact solve) stops Newton with its reason, and the state
    of the last good step is kept."""
    keys = {f"porodolfinx_newton_{inner}{key}": value
            for key, value in (("ksp_type", "cg"), ("pc_type", "jacobi"), ("ksp_max_it", 1), ("ksp_rtol", 1e-14),
                               ("ksp_error_if_not_converged", 0))}
    with petsc_options(keys):
        stepper = interval_stepper(box_config("doubly_incompressible", 2, 8, "block"), COMM)
        before = stepper.w.x.array.copy()
        with pytest.raises(SolverError, match=expected):
            stepper.step()
        assert np.array_equal(stepper.w.x.array, before)


@pytest.mark.fast
def test_3d_label_split_at_its_iteration_limit_does_not_stop_newton():
    """In 3D the label split is GMRES to 1e-5 with at most 100 iterations (2D: LU); an iteration
    limit it meets leaves the outer FGMRES an inexact label solve, not a failed Newton step. Held
    to 2 iterations here, the 3D box's two steps still converge to the same state as with the
    default split (to the Newton tolerance's reach).

    Bug this catches: the 3D defaults without ``fieldsplit_labels_ksp_converged_maxits`` (the
    split's DIVERGED_MAX_IT raised as a failed inner solve: "linear solve failed")."""
    runs = []
    for limit in (None, 2):
        keys = {} if limit is None else {"porodolfinx_newton_fieldsplit_labels_ksp_max_it": limit}
        with petsc_options(keys):
            stepper = interval_stepper(box_config("doubly_incompressible", 3, 3, "block"), COMM)
            for _ in range(2):
                stepper.step()
        runs.append(stepper.w.x.array.copy())
    scale = COMM.allreduce(float(np.abs(runs[0]).max()), op=MPI.MAX)
    difference = COMM.allreduce(float(np.abs(runs[1] - runs[0]).max()), op=MPI.MAX)
    assert difference <= 1e-6 * scale


def test_sneeze_with_block_solver_matches_mumps(tmp_path_factory):
    """The coarse 2D sneeze (open top, no-slip walls, blended material, the ostia's valves and the
    ring, the water's viscosity; at k = 1e-10 m^2, without the pump and the osculum's plug, as the
    3D defaults have them) over its first 120 s, with a
    fresh Jacobian each iteration as there: the block solver reproduces the MUMPS run's volumes to
    1e-5 of their size. Both Newtons stop at 1e-11, the block solver's residual ending at up to
    its Krylov tolerance 0.3 atol against MUMPS's round-off; measured on the water that left the
    tissue (0.0022 mm^2: the section's hoop stiffness holds the wall against the ring's squeeze,
    it was 0.02 before): 2.7e-6 serial, 4.4e-6 on 2 ranks (the same 6e-9 mm^2 absolute as before
    the hoop stiffness). With the kept
    Jacobian the first step took 20 Newton iterations at the block solver's floor, and one CI
    machine's 2-rank run stopped there."""
    from porodolfinx.sneeze import run_sneeze
    from porodolfinx.sneeze_config import SneezeConfig

    base = SneezeConfig().replace(mesh=dict(size_factor=3.0), time=dict(dt=20.0, t_end=120.0),
                                  output=dict(interval=60.0), material=dict(permeability=1e-10),
                                  pump=dict(enabled=False),
                                  protocol=dict(rest_s=0.0, osculum_closure=0.0, osculum_amplitude=0.2))
    runs = {}
    for solver in ("block", "mumps"):
        path = tmp_path_factory.mktemp(f"sneeze_{solver}") if COMM.rank == 0 else None
        path = COMM.bcast(path, root=0)
        solver_options = dict(linear_solver=solver, atol=1e-11, reuse_jacobian=False)
        runs[solver] = run_sneeze(base.replace(solver=solver_options), path, COMM, progress=False, plots=False)
        assert runs[solver].completed, f"{solver}: {runs[solver].message}"
    for key in ("expelled_volume", "sponge_volume", "solid_volume", "water_left_tissue"):
        block, direct = (np.asarray(runs[s].series[key]) for s in ("block", "mumps"))
        assert np.abs(block - direct).max() <= 1e-5 * np.abs(direct).max(), key


def test_block_solver_takes_the_plug_closing(tmp_path_factory):
    """The coarse 2D sneeze with the full model (the pump, the water's viscosity, k = 1e-12 m^2,
    the default ring and plug) on the block solver, through the osculum's constriction (the plug
    closes from 40 to 80 s) into the inflation: it completes at 30.5 Krylov iterations per Newton
    iteration on average serial, 31.2 on 2 ranks (at most 60 asserted; max 52). Bug it catches:
    the plug's drag on the water left out of the multiplier's Schur approximation (the water's
    coefficient a_f): the Krylov solve then stalls at 300 iterations in the closing step, and the
    run stops at t = 60 s (mean 227 before)."""
    from porodolfinx.sneeze import run_sneeze
    from porodolfinx.sneeze_config import SneezeConfig

    protocol = dict(cycles=1, rest_s=40.0, osculum_contraction_s=40.0, inflation_s=100.0)
    cfg = SneezeConfig().replace(mesh=dict(size_factor=3.0), time=dict(dt=20.0, t_end=120.0),
                                 output=dict(interval=60.0), material=dict(permeability=1e-12), protocol=protocol,
                                 solver=dict(linear_solver="block", atol=1e-11, reuse_jacobian=False))
    path = COMM.bcast(tmp_path_factory.mktemp("plug_block") if COMM.rank == 0 else None, root=0)
    result = run_sneeze(cfg, path, COMM, progress=False, plots=False)
    assert result.completed, result.message
    iterations = result.stepper.linear_iterations
    assert np.mean(iterations) <= 60, iterations


@pytest.mark.fast
def test_friction_transform_is_undone_exactly():
    """The velocity split in the variables (u_f - beta u_s, u_s) with an exact (LU) solve inside
    is the exact inverse of the velocity block, as without the transform: the same Krylov counts
    and the same states (2D box, two steps of 10 elastic times, where the friction outweighs the
    inertia: beta up to 0.91). Bugs it catches: the right-hand side not
    transformed (T^T), or the solution not transformed back (u_f = w + beta u_s): either makes
    the split's solve inexact (more Krylov iterations) or wrong."""
    prefix = "porodolfinx_newton_fieldsplit_velocity_"
    runs = {}
    for transform in ("true", "false"):
        with petsc_options({prefix + "friction_transform": transform, prefix + "nodal_pc_type": "lu"}):
            runs[transform] = advance(box_config("doubly_incompressible", 2, 8, "block", dt=10.0))
    on, off = runs["true"], runs["false"]
    assert on.linear_iterations == off.linear_iterations, (on.linear_iterations, off.linear_iterations)
    scale, difference = state_difference(on, off)
    assert difference <= 1e-9 * scale, (difference, scale)
    velocity_split = on.block.split_solvers["velocity"].getPC().getPythonContext()
    while not hasattr(velocity_split, "beta"):  # NodalVelocity, inside the corrections that wrap it
        velocity_split = velocity_split.inner
    assert velocity_split.beta.max() > 0.8  # the friction dominates


def test_friction_transform_keeps_krylov_counts_with_the_ostia_closed(tmp_path_factory):
    """The coarse 2D pumping sneeze on the block solver through the ostia's closing (dermal
    friction 1000 times the tissue's) to t = 240 s: with the velocity split in the variables
    (u_f - beta u_s, u_s) the Krylov solve takes 73.4 iterations per Newton iteration in the
    steps with the ostia closed, serial (asserted: at most 95). Bug it catches: beta = 0 (the
    per-component AMG's coarse u_s moving against a fixed u_f meets the closed dermis' friction):
    then 129."""
    from helpers import coarse_sneeze

    COARSE = coarse_sneeze()
    from porodolfinx.sneeze import run_sneeze

    cfg = COARSE.replace(pump=dict(enabled=True), time=dict(t_end=240.0),
                         solver=dict(linear_solver="block"))
    path = COMM.bcast(str(tmp_path_factory.mktemp("ostia_block")) if COMM.rank == 0 else None, root=0)
    result = run_sneeze(cfg, path, COMM, progress=False, plots=False)
    assert result.completed, result.message
    series = {key: np.asarray(result.series[key]) for key in ("newton_iterations", "krylov_iterations", "ostia_closed")}
    closed = (series["ostia_closed"] == 1) & (series["newton_iterations"] > 0)
    assert closed.sum() >= 3, series["ostia_closed"]
    per_newton = series["krylov_iterations"][closed].sum() / series["newton_iterations"][closed].sum()
    assert per_newton <= 95, per_newton


def test_step_after_a_failed_factorisation_factorises_again():
    """After a MUMPS failure (here a 1 MB memory limit set on the factor, INFOG(1) = -19) the
    next step starts from a new factor and reaches the state of a run that never failed (to
    round-off). Bug it catches: the factor kept; PETSc then skips every later numerical
    factorisation while INFOG(1) < 0, so each retried step fails at once (the sneeze's
    substeps after a runaway iterate all failed so)."""
    cfg = box_config("doubly_incompressible", 2, 8, "mumps")
    reference = advance(cfg, steps=1)
    stepper = interval_stepper(cfg, COMM)
    stepper.ksp.getPC().getFactorMatrix().setMumpsIcntl(23, 1)
    with pytest.raises(SolverError, match=r"MUMPS INFOG\(1\) = -19"):
        stepper.step()
    stepper.step()
    scale, difference = state_difference(stepper, reference)
    assert difference <= 1e3 * np.finfo(float).eps * scale


@pytest.mark.fast
def test_failed_factorisation_names_the_mumps_error():
    """A MUMPS factorisation that runs out of memory (here a 1 MB limit, ICNTL(23)) stops
    Newton with MUMPS's own error code and meaning, and the last good state is kept."""
    with petsc_options({"porodolfinx_newton_mat_mumps_icntl_23": 1}):
        stepper = interval_stepper(box_config("doubly_incompressible", 2, 8, "mumps"), COMM)
        before = stepper.w.x.array.copy()
        with pytest.raises(SolverError, match=r"DIVERGED_PC_FAILED .*MUMPS INFOG\(1\) = -19: the memory limit"):
            stepper.step()
        assert np.array_equal(stepper.w.x.array, before)
