"""The column ([domain] periodic = false): refused inputs, the plate's constraint, and the
analytical references checked against limits they must reach independently of the FEM.

The benchmarks themselves (Terzaghi, Mandel, flow through a layer, the column's waves) are the
demos, run by test_demos.py; their asserts compare the FEM with these references.
"""

import math

import numpy as np
import pytest

from porodolfinx import analytical
from porodolfinx.cli import main
from porodolfinx.config import Config, ConfigError, load_config
from porodolfinx.layout import LAYOUT

from helpers import assert_refused, write_shared

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

COLUMN = '[domain]\nperiodic = false\n'
COLUMN_2D = '[domain]\nperiodic = false\ndim = 2\ncells = 4\n'
# (TOML text, words the one-line message must contain)
REFUSED = {
    "load on a periodic domain": ("[load]\ntraction = 0.1\n", ["[load] traction", "periodic"]),
    "face kind on a periodic domain": ('[boundary]\nleft = "fixed"\n', ["[boundary] left", "periodic = false"]),
    "unknown face kind": (COLUMN + '[boundary]\nright = "drainage"\n', ["[boundary] right", "did you mean 'drained'"]),
    "two kinds for one face": (COLUMN_2D + '[boundary]\nsides = "free_slip"\ntop = "plate"\n'
                               '[load]\nforce = 1.0\n', ["[boundary] top", "two kinds", "sides"]),
    "plate on several faces": (COLUMN_2D + '[boundary]\nsides = "plate"\n[load]\nforce = 1.0\n',
                               ["[boundary] sides", "one rigid face"]),
    "face the dimension lacks": (COLUMN + '[boundary]\ntop = "drained"\n', ["[boundary] top", "1D column"]),
    "3D face in 2D": (COLUMN_2D + '[boundary]\nfront = "drained"\n', ["[boundary] front"]),
    "non-finite load": (COLUMN + '[boundary]\nright = "loaded"\n[load]\ntraction = nan\n',
                        ["[load] traction", "finite"]),
    "infinite force": (COLUMN + '[boundary]\nright = "plate"\n[load]\nforce = inf\n', ["[load] force", "finite"]),
    "loaded face without traction": (COLUMN + '[boundary]\nright = "loaded"\n', ["[boundary] right", "[load] traction"]),
    "traction without a loaded face": (COLUMN + '[load]\ntraction = 0.1\n', ["[load] traction", "'loaded'"]),
    "force without a plate": (COLUMN + '[load]\nforce = 0.1\n', ["[load] force", "'plate'"]),
    "pressure drop on a fixed left face": (COLUMN + '[load]\npressure_drop = 0.1\n',
                                           ["[load] pressure_drop", "left face", "'fixed'"]),
    "negative ramp": (COLUMN + '[boundary]\nright = "loaded"\n[load]\ntraction = 0.1\nramp = -1.0\n',
                      ["[load] ramp", ">= 0"]),
}


@pytest.mark.parametrize("name", REFUSED)
def test_bad_column_input_is_refused(name, shared_tmp_path, comm, capsys):
    """Each is refused before any mesh: exit 2, one line naming the key, nothing written."""
    text, words = REFUSED[name]
    path = shared_tmp_path / "bad.toml"
    write_shared(comm, path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    for word in words:
        assert word in str(err.value), str(err.value)
    outdir = shared_tmp_path / "out"
    assert_refused([["run", path, "--output", outdir, "--quiet"]], words, comm, capsys, outdir)


def test_reduced_solver_refuses_the_column(shared_tmp_path, comm, capsys):
    path = shared_tmp_path / "column.toml"
    write_shared(comm, path, COLUMN)
    assert main(["reduced1d", str(path), "--output", str(shared_tmp_path / "out"), "--quiet"]) == 2
    if comm.rank == 0:
        assert "periodic interval only" in capsys.readouterr().err
    assert not (shared_tmp_path / "out").exists()


def test_plate_on_a_face_not_normal_to_an_axis_is_refused(comm):
    """A rotated box has no axis-aligned faces: a plate (and free slip) there is refused by name."""
    from porodolfinx.boundary import BoundaryError
    from porodolfinx.column import column_boundary, column_mesh

    cfg = Config().replace(domain={"periodic": False, "dim": 2, "cells": 4, "cross_cells": 4},
                           boundary={"left": "free_slip", "right": "drained", "top": "plate"}, load={"force": 1.0})
    msh, tags = column_mesh(cfg, comm)
    angle = math.radians(30)
    x, y = msh.geometry.x[:, 0].copy(), msh.geometry.x[:, 1].copy()
    msh.geometry.x[:, 0] = math.cos(angle) * x - math.sin(angle) * y
    msh.geometry.x[:, 1] = math.sin(angle) * x + math.cos(angle) * y
    with pytest.raises(BoundaryError, match="left.*normal to a coordinate axis"):
        column_boundary(cfg, msh, tags)


def test_plate_moves_rigidly_and_carries_the_force(comm):
    """After a Mandel run the plate's normal velocities of both phases are one value (the MPC),
    and the total normal force on it (effective stress minus mu) balances the load.

    Bug this catches: leaving out the plate's multiplier terms (-mu (g v_f + (1-g) v_s) . n) makes
    the natural condition the effective force alone, and the pore pressure's share is added on top
    (measured: the settlement 1.7x Mandel's, the centre pressure 1.9 p0; demos/mandel.py fails too)."""
    from mpi4py import MPI

    from porodolfinx.column import ColumnBox
    from porodolfinx.driver import Driver
    from porodolfinx.verification import mandel_config, mandel_reference

    cfg = mandel_config(cells=4, dt=0.05, time_factor=0.05)
    scenario = ColumnBox(cfg)
    result = Driver(scenario, comm, progress=False).run()
    stepper = scenario.stepper
    W = stepper.W
    facets = scenario.boundary.facets("top")
    from dolfinx import fem

    values = []
    for field in ("u_f", "u_s"):
        sub = LAYOUT.sub(W, field, 1)
        space, _ = sub.collapse()
        dofs = fem.locate_dofs_topological((sub, space), 1, facets)[0]
        values.append(stepper.w.x.array[dofs])
    local = np.concatenate(values)
    lo = comm.allreduce(local.min() if local.size else np.inf, op=MPI.MIN)
    hi = comm.allreduce(local.max() if local.size else -np.inf, op=MPI.MAX)
    assert hi - lo <= 1e-12 * max(abs(hi), 1e-30) + 1e-18
    # the settlement follows Mandel's within 2 % of its drained value at this coarse level
    ref = mandel_reference(cfg)
    settlement = result.series["settlement"][-1]
    assert abs(settlement - ref.plate_settlement(result.series["t"][-1])) < 0.02 * ref.plate_settlement(1e9)
    # the per-step timings (benchmarks/cube_step.py reads the steps after the first): one per step,
    # adding up to the steps' time, assembly, residuals and linear solves within each step's wall time
    # (bug: a step loop that does not count its steps, or the timers read at the step's end: zero shares)
    walls = [step["wall"] for step in result.step_seconds]
    assert len(walls) == result.steps
    assert abs(sum(walls) - result.seconds["steps"]) <= 1e-9 * result.seconds["steps"]
    assert all(0 < step["assembly"] + step["residual"] + step["linear"] <= step["wall"] for step in result.step_seconds)
    assert all(step["residual"] > 0 for step in result.step_seconds)


# -- the references, against limits they must reach on their own -----------------------------
def _model(kind, **values):
    return Config().replace(model={"kind": kind, "K": 10.0, **values}).model


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_terzaghi_reference_limits(kind):
    """t = 0+: the undrained pressure B T everywhere inside; t -> inf: p = 0 and the drained
    settlement T L / M_oed; c_v = g0^2 alpha / K for incompressible constituents (docs/formulation.md, section 3)."""
    biot = analytical.biot_parameters(_model(kind), 1)
    ref = analytical.Terzaghi(biot, 1.0, 1.0)
    B = 1.0 if kind == "doubly_incompressible" else 0.5
    assert np.allclose(ref.pressure([0.0, 0.3, 0.6], 1e-7), B, atol=2e-3)
    assert abs(ref.settlement(1e6) - 1.0 / biot.oedometric) < 1e-12
    assert np.allclose(ref.pressure([0.0, 0.5], 1e6), 0.0, atol=1e-12)
    if kind == "doubly_incompressible":
        assert math.isclose(biot.consolidation_1d, 0.5 ** 2 * 1.0 / 10.0)
    # a ramp changes the history, not the end state
    ramped = analytical.Terzaghi(biot, 1.0, 1.0, ramp=5.0)
    assert abs(ramped.settlement(1e6) - ref.settlement(1e6)) < 1e-12


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_mandel_reference_limits(kind):
    """Undrained (t = 0+): p = p0 = F B (1 + nu_u) / (3a) uniformly and the plate settles by the
    undrained plane-strain value b F (1 - nu_u) / (2 G a); drained: b F (1 - nu) / (2 G a); the
    Cheng-Detournay consolidation coefficient equals k M (lambda + 2G) / (lambda_u + 2G)."""
    biot = analytical.biot_parameters(_model(kind), 2)
    ref = analytical.Mandel(biot, a=1.0, b=0.7, force=2.0)
    nu, nu_u, G, B = biot.poisson(), biot.poisson(True), biot.shear, biot.skempton
    # c t / a^2 = 1e-6 (the core's pressure rises as sqrt(t), so it must be this early; 3000 terms
    # resolve the drained edge's layer there)
    early = analytical.Mandel(biot, a=1.0, b=0.7, force=2.0, terms=3000)
    assert np.allclose(early.pressure(np.linspace(0, 0.9, 7), 1e-6 / ref.consolidation) / ref.initial_pressure(), 1.0,
                       atol=5e-3)
    assert math.isclose(ref.plate_settlement(1e-12), 0.7 * 2.0 * (1 - nu_u) / (2 * G), rel_tol=1e-3)
    assert math.isclose(ref.plate_settlement(1e9), 0.7 * 2.0 * (1 - nu) / (2 * G), rel_tol=1e-9)
    c_cd = 2 * biot.mobility * B ** 2 * G * (1 - nu) * (1 + nu_u) ** 2 / (9 * (1 - nu_u) * (nu_u - nu))
    assert math.isclose(ref.consolidation, c_cd, rel_tol=1e-9)
    peak = max(ref.pressure([0.0], t)[0] for t in np.linspace(0.01, 10, 200)) / ref.initial_pressure()
    assert peak > 1.02  # the Mandel-Cryer effect


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
@pytest.mark.parametrize("friction", ["constant", "kozeny_carman"])
def test_steady_flow_reference_tends_to_darcy(kind, friction):
    """At a vanishing pressure drop the steady flux is Darcy's, (g0^2 / K) P / L, and the layer
    is stress-free upstream (X_x = 1 at p = P)."""
    model = _model(kind, friction=friction)
    ref = analytical.SteadyFlow(model, 1.0, 1e-7)
    assert math.isclose(ref.flux, model.g0 ** 2 / model.K * 1e-7, rel_tol=1e-5)
    s, g = ref.state(1e-7)
    assert math.isclose(s, 1.0, abs_tol=1e-6) and math.isclose(g, model.g0, abs_tol=1e-6)


def test_telegraph_reference_front_speed():
    """Without friction the strain front reaches the bottom after L / sqrt(g0 alpha / m) (plus
    half the ramp, where the smooth load reaches half its value)."""
    model = Config().replace(model={"kind": "doubly_incompressible", "K": 0.0}).model
    ref = analytical.Telegraph(model, 10.0, 1.0, ramp=1.0, terms=400)
    t = np.linspace(0, 16, 1601)
    strain = ref.bottom_strain(t)
    from porodolfinx.verification import arrival

    # the reflection at the fixed bottom doubles the strain: half the static strain arrives when
    # the incident front has reached a quarter of its value, a little before its half-time
    arrive = arrival(t, strain, 0.5)
    assert abs(arrive - (10.0 / ref.wave_speed + 0.5)) < 0.35
    assert abs(np.abs(strain[t > arrive + 1.5]).min() - 2.0) < 0.05  # the doubled strain behind the front


def test_load_ramp_is_smooth_and_reaches_the_load():
    from porodolfinx.boundary import Ramp

    course = Ramp(Config().replace(load={"ramp": 2.0}).load.ramp)  # the column's loads' time course
    assert course.factor(0.0) == 0.0 and course.factor(2.0) == 1.0 and course.factor(5.0) == 1.0
    assert math.isclose(course.factor(1.0), 0.5)
    assert np.allclose(analytical.load_fraction(np.array([0.0, 1.0, 3.0]), 2.0), [0.0, 0.5, 1.0])
