"""Boundary conditions on tagged facets: no slip, free slip and an open boundary in a 2D box
with a Gaussian muscle patch (fibres at 30 degrees)."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.boundary import Boundary, BoundaryError, FreeSlip, NoSlip, Open
from porodolfinx.config import Config
from porodolfinx.forms import Fields
from porodolfinx.muscle import LabelMuscle
from porodolfinx.timestepping import TimeStepper

MARKERS = {"left": 1, "right": 2, "bottom": 3, "top": 4}
WALL = {"no_slip": NoSlip, "free_slip": FreeSlip}
BOTH = ("fluid", "solid")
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
                          boundary=Boundary(msh, tags, MARKERS, conditions), muscle=LabelMuscle(cfg.muscle, cfg.domain, msh))
    f = Fields.of(stepper.w)
    g = stepper.model.porosity(f)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)
    solid = fem.form((1 - g) * stepper.model.dx)
    top_flux = fem.form(ufl.dot(g * f.u_f + (1 - g) * f.u_s, ufl.FacetNormal(msh)) * ds(MARKERS["top"]))

    def integral(form):
        return comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    n = ufl.FacetNormal(msh)
    walls = ds(MARKERS["left"]) + ds(MARKERS["right"]) + ds(MARKERS["bottom"])

    def normal_and_tangential(u, measure):
        normal = ufl.dot(u, n)
        tangential = u - normal * n
        return fem.form(normal ** 2 * measure), fem.form(ufl.dot(tangential, tangential) * measure)

    wall_forms = {phase: normal_and_tangential(u, walls) for phase, u in (("fluid", f.u_f), ("solid", f.u_s))}
    top_forms = {"fluid": normal_and_tangential(f.u_f, ds(MARKERS["top"]))}
    interior = {"u": fem.form((ufl.dot(f.u_f, f.u_f) + ufl.dot(f.u_s, f.u_s)) * stepper.model.dx),
                "mu": fem.form(f.lam ** 2 * stepper.model.dx), "mu_top": fem.form(f.lam ** 2 * ds(MARKERS["top"])),
                "gross_top": fem.form(abs(ufl.dot(f.u_f, n)) * ds(MARKERS["top"]))}
    E0, solid0 = stepper.diagnostics()["E"], integral(solid)
    work = outflow = 0.0
    flux_old = 0.0
    for _ in range(int(round(T_END / dt))):
        stepper.step()
        dissipation, power = stepper.step_rates()
        work += dt * (power - dissipation)
        flux = integral(top_flux)
        outflow += 0.5 * dt * (flux + flux_old)
        flux_old = flux
    end = stepper.diagnostics()
    area, perimeter = 2 * L * WIDTH, 2 * (2 * L + WIDTH)
    rms = {name: np.sqrt(integral(form) / (perimeter if name in ("mu_top", "gross_top") else area))
           for name, form in interior.items()}
    rms["gross_top"] = integral(interior["gross_top"])
    for place, forms in (("wall", wall_forms), ("top", top_forms)):
        for phase, (normal, tangential) in forms.items():
            rms[f"{place}_{phase}_normal"] = np.sqrt(integral(normal) / perimeter)
            rms[f"{place}_{phase}_tangential"] = np.sqrt(integral(tangential) / perimeter)
    return dict(energy_residual=(end["E"] - E0 - work) / work, solid_drift=(integral(solid) - solid0) / solid0,
                outflow=outflow, gross=end["M_gross"], rms=rms)


@pytest.mark.parametrize("kind", ["no_slip", "free_slip"])
def test_closed_box_balances_energy_and_keeps_the_solid(kind, comm):
    """Walls do no work: E(t) - E(0) = muscle work - dissipation, to the time-discretisation error
    (measured 4.3e-5 no slip, 3.4e-5 free slip at n = 8); the solid volume is kept (8e-8)."""
    walls = [WALL[kind](m, BOTH) for m in MARKERS]
    result = run_box(comm, 8, walls, pin=True)
    assert result["gross"] > 1e-3
    assert abs(result["energy_residual"]) < 1e-4
    assert abs(result["solid_drift"]) < 1e-6


def _walls(kind):
    return [WALL[kind](m, BOTH) for m in ("left", "right", "bottom")]


@pytest.mark.fast
@pytest.mark.parametrize("kind", ["no_slip", "free_slip"])
def test_walls_hold_what_their_kind_says(kind, comm):
    """On the walls: no slip gives u = 0; free slip gives u . n = 0 with the tangential velocity
    free (nonzero, at least a tenth of the interior rms). Catches a free slip that also fixes the
    tangential component (it would pass the energy balance above) and a no slip that leaves
    the tangential velocity free."""
    top = [WALL[kind]("top", BOTH)]
    rms = run_box(comm, 8, _walls(kind) + top, pin=True)["rms"]
    tiny = 1e3 * np.finfo(float).eps * rms["u"]
    for phase in ("fluid", "solid"):
        assert rms[f"wall_{phase}_normal"] <= tiny
        if kind == "no_slip":
            assert rms[f"wall_{phase}_tangential"] <= tiny
        else:
            assert rms[f"wall_{phase}_tangential"] >= 0.1 * rms["u"], (phase, rms)


def open_top_failures(result) -> list[str]:
    """What an open top (mu = 0, the mixture crossing it) violates in ``result``: mu on the top
    (against its interior rms), a gross normal flux through the top below 1e-3 of the interior
    speed times its length, a net outflow above 10 % of the gross flux over the run (measured
    8.6 % at n = 8, 3.8 % at n = 16: it converges at first order)."""
    rms = result["rms"]
    failures = []
    if rms["mu_top"] > 1e3 * np.finfo(float).eps * rms["mu"]:
        failures.append(f"mu on the top: rms {rms['mu_top']:.2e} (interior {rms['mu']:.2e})")
    if rms["gross_top"] < 1e-3 * rms["u"] * 2 * L:
        failures.append(f"no flow through the top: gross flux {rms['gross_top']:.2e}")
    if abs(result["outflow"]) > 0.1 * rms["gross_top"] * T_END:
        failures.append(f"net outflow {result['outflow']:.2e}")
    return failures


OPEN_TOP = [Open("top"), FreeSlip("top", ("solid",))]


def test_open_top_lets_water_through_with_no_net_volume(comm):
    """The open top: mu = 0 there, water crosses it (gross |u_f . n| flux), but incompressibility
    keeps the net outflow at zero up to the discretisation: measured 2.1e-4 (n = 8) and 1.1e-4
    (n = 16) of the gross momentum. Catches the open condition removed (mu is then free on the
    top) or replaced by a closed wall (no gross flux): see the next test."""
    coarse, fine = (run_box(comm, n, _walls("free_slip") + OPEN_TOP, pin=False) for n in (8, 16))
    assert open_top_failures(coarse) == [] and open_top_failures(fine) == []
    assert abs(coarse["outflow"]) < 1e-2 * coarse["gross"]
    assert abs(fine["outflow"]) < 0.65 * abs(coarse["outflow"])


@pytest.mark.parametrize("top", ["free_slip", "none"])
def test_a_closed_top_fails_the_open_top_check(top, comm):
    """The open-top check must be able to fail: a free-slip top has no gross flux, a top without
    any condition (the open one removed) leaves mu free there."""
    conditions = _walls("free_slip") + ([FreeSlip("top", BOTH)] if top == "free_slip" else [])
    failures = open_top_failures(run_box(comm, 8, conditions, pin=top == "free_slip"))
    assert failures, top


@pytest.mark.fast
def test_unknown_marker_phase_and_condition_are_refused():
    with pytest.raises(BoundaryError, match="marker = 'lid': unknown facet marker; known: bottom, left, right, top"):
        Boundary(None, None, MARKERS, (NoSlip("lid"),))
    with pytest.raises(BoundaryError, match="top: phase 'liquid': must be one of 'fluid', 'solid'"):
        NoSlip("top", ("liquid",))
    with pytest.raises(BoundaryError, match="'slippery': not a porodolfinx.boundary.Condition"):
        Boundary(None, None, MARKERS, ("slippery",))


@pytest.mark.fast
def test_an_axis_off_r_equal_zero_is_refused(comm):
    """An :class:`Axis` on the box's left side x = -1 is refused on every rank, naming the marker
    and the distance; on the side x = 0 of a box [0, 2] x [0, 2] it is accepted. Bugs it
    catches: no check at all (the axis condition then imposes u_r = 0 on a wall)."""
    from porodolfinx.boundary import Axis

    msh, tags = tagged_box(comm, 4)
    with pytest.raises(BoundaryError, match=r"left = 'axis'.*\(some are 1 from it\)"):
        Boundary(msh, tags, MARKERS, (Axis("left"),)).check_axis(Axis("left"))
    shifted = mesh.create_rectangle(comm, [[0.0, 0.0], [2.0, 2.0]], [4, 4], mesh.CellType.triangle)
    facets = mesh.locate_entities_boundary(shifted, 1, lambda x: np.isclose(x[0], 0.0))
    axis_tags = mesh.meshtags(shifted, 1, np.sort(facets), np.full(len(facets), 1, dtype=np.int32))
    Boundary(shifted, axis_tags, {"axis": 1}, (Axis("axis"),)).check_axis(Axis("axis"))
