"""Run configuration: a TOML file mapped onto frozen, validated dataclasses.

Every section is a frozen dataclass whose ``__post_init__`` refuses values outside
the physical range with a :class:`ConfigError` that names the key, the value and
what is allowed. :func:`load_config` additionally refuses unknown sections and keys
(with a did-you-mean suggestion) and wrong types, before any solver is built.

The sections ``model``, ``muscle``, ``domain``, ``time``, ``output`` and ``initial``
are shared by every 1D solver (the reduced method-of-lines solver and the FEniCSx
interval mode), so one file drives both.  Symbols follow the paper
(Farkhutdinov, Gay-Balmaz, Putkaradze); all quantities are dimensionless as in the
paper's 1D section (lengths in units of the muscle size, stresses in units of the
elastic modulus, times in units of the elastic wave time).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
import typing
from pathlib import Path

MODEL_KINDS = ("compressible_matrix", "doubly_incompressible")
POTENTIAL_KINDS = ("paper",)  # names of porodolfinx.potentials.POTENTIALS
FRICTION_KINDS = ("constant", "kozeny_carman")
COORDINATE_SYSTEMS = ("cartesian", "axisymmetric")  # [model] coordinates (porodolfinx.coordinates)
LINEAR_SOLVERS = ("mumps", "block", "petsc_options")
MUSCLE_KINDS = ("pulse", "travelling", "patch", "none")
INITIAL_KINDS = ("rest", "gaussian", "mode")
DERIVATIVE_KINDS = ("central", "spectral")
INTEGRATORS = ("LSODA", "DOP853", "RK45", "BDF", "Radau")
TIME_SCHEMES = ("midpoint", "bdf2")  # the names of porodolfinx.schemes.SCHEME_TYPES


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range."""


def _require(condition: bool, section: str, key: str, value, allowed: str) -> None:
    if not condition:
        raise ConfigError(f"[{section}] {key} = {value!r}: {allowed}")


def _require_finite(section: str, obj) -> None:
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if isinstance(value, float):
            _require(math.isfinite(value), section, field.name, value, "must be a finite number")


def require_multiple_of_dt(section: str, key: str, value: float, dt: float, context: str = "") -> None:
    """``value`` (t_end, an output interval) must be a whole number of steps ``dt``."""
    ratio = value / dt
    _require(abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio), section, key, value,
             f"must be a whole multiple of [time] dt = {dt!r}{context}")


def _require_choice(section: str, key: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        close = difflib.get_close_matches(value, choices, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(f"[{section}] {key} = {value!r}: must be one of {', '.join(map(repr, choices))}{hint}")


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Material model (paper section 'Simplification: one-dimensional dynamics').

    kind:   "compressible_matrix" (`PDE_XY`) or "doubly_incompressible"
            (`PDE_XY_2_incompressible`).
    g0:     reference porosity (fluid volume fraction), 0 < g0 < 1.
    rho_f:  intrinsic fluid density.
    rho_s0: reference matrix density per mixture volume (`rho_s_int`).
    K:      Darcy friction coefficient (`Darcy_law`), K >= 0.
    alpha:  matrix stiffness in the potential `_sp_potential_0`, alpha > 0.
    beta:   pore-volume stiffness in `_sp_potential_0`, beta >= 0; in the doubly
            incompressible model its term vanishes identically (`pot_incompressible`).
    shear:  shear modulus of the frame-indifferent 2D/3D potential (no effect in 1D; a 2D/3D
            body strained along one axis reproduces the 1D model exactly only with shear = 0).
    friction: "constant" (K) or "kozeny_carman" (K (1-g)^2 g0 / ((1-g0)^2 g), equal to K
            at g = g0; FEniCSx solvers only).
    potential: the potential V(b, g) of the FEniCSx solvers ("paper": `_sp_potential_0` and its
            frame-indifferent form, see porodolfinx.potentials).
    viscosity: the fluid's dynamic viscosity mu_f >= 0 (0: the paper's inviscid fluid): a viscous
            stress 2 mu_f g eps(u_f) in the fluid's momentum, a Rayleigh dissipation in the
            Lagrange-d'Alembert principle (the sneeze's open water: without it a pumped jet is
            inviscid, and a constricted osculum offers no resistance).
    fluid_label: "transported" (d_t Y + grad Y u_f = 0) or "frozen" (phi stays at its initial
            value): the doubly incompressible model's fluid label is passive (no term depends on
            it), and a steady through-flow (a pumping sponge) moves the water many cells a step,
            where its transport is useless and ruins Newton's convergence.
    coordinates: "cartesian" or "axisymmetric" ((r, z) on a 2D mesh of the half-plane r >= 0, a
            body of revolution without swirl: porodolfinx.coordinates).
    """

    kind: str = "compressible_matrix"
    g0: float = 0.5
    rho_f: float = 1.0
    rho_s0: float = 1.0
    K: float = 1.0
    alpha: float = 1.0
    beta: float = 1.0
    shear: float = 0.5
    friction: str = "constant"
    potential: str = "paper"
    viscosity: float = 0.0
    fluid_label: str = "transported"
    coordinates: str = "cartesian"

    def __post_init__(self):
        _require_finite("model", self)
        _require_choice("model", "kind", self.kind, MODEL_KINDS)
        _require_choice("model", "potential", self.potential, POTENTIAL_KINDS)
        _require_choice("model", "friction", self.friction, FRICTION_KINDS)
        _require(self.shear >= 0.0, "model", "shear", self.shear, "must be >= 0")
        _require(0.0 < self.g0 < 1.0, "model", "g0", self.g0, "must satisfy 0 < g0 < 1")
        _require(self.rho_f > 0.0, "model", "rho_f", self.rho_f, "must be > 0")
        _require(self.rho_s0 > 0.0, "model", "rho_s0", self.rho_s0, "must be > 0")
        _require(self.K >= 0.0, "model", "K", self.K, "must be >= 0")
        _require(self.alpha > 0.0, "model", "alpha", self.alpha, "must be > 0")
        _require(self.beta >= 0.0, "model", "beta", self.beta, "must be >= 0")
        _require(self.viscosity >= 0.0, "model", "viscosity", self.viscosity, "must be >= 0")
        _require_choice("model", "fluid_label", self.fluid_label, ("transported", "frozen"))
        _require_choice("model", "coordinates", self.coordinates, COORDINATE_SYSTEMS)
        _require(self.fluid_label == "transported" or self.kind == "doubly_incompressible", "model", "fluid_label",
                 self.fluid_label, "can be 'frozen' only with kind = 'doubly_incompressible' (elsewhere g depends on it)")


@dataclasses.dataclass(frozen=True)
class MuscleConfig:
    """Muscle stress s(t, X) as a function of the solid label X.

    kind "pulse" (`s_eq_sims`):       s = S0 exp(-t/T - X^2/W^2)
    kind "travelling" (`prescribed_S`): s = S0 exp(-(X - U t)_per^2 / W^2)
    kind "patch" (2D/3D FEniCSx):    s = S0 exp(-t/T - |X - c|^2/W^2), c the box centre
    kind "none":                      s = 0
    S0 amplitude (units of the elastic modulus), W width, T decay time, U speed.
    In 2D/3D the stress acts along the fibre a0 = (cos fibre_angle, sin fibre_angle, 0)
    (degrees) pushed forward by the deformation; in 1D the fibre is the axis.
    fibre: instead of fibre_angle, a direction [a_x, a_y(, a_z)] of the domain's dimension
    (normalised; it must not have zero length).
    """

    kind: str = "pulse"
    S0: float = 0.1
    W: float = 1.0
    T: float = 1.0
    U: float = 0.5
    fibre_angle: float = 0.0
    fibre: tuple = ()

    def __post_init__(self):
        _require_finite("muscle", self)
        if self.fibre:
            _require(all(math.isfinite(c) for c in self.fibre), "muscle", "fibre", list(self.fibre),
                     "must be finite numbers")
            _require(math.hypot(*self.fibre) > 0, "muscle", "fibre", list(self.fibre),
                     "must have nonzero length")
        _require_choice("muscle", "kind", self.kind, MUSCLE_KINDS)
        _require(self.W > 0.0, "muscle", "W", self.W, "must be > 0")
        _require(self.T > 0.0, "muscle", "T", self.T, "must be > 0")


CELL_KINDS = ("simplex", "tensor")


@dataclasses.dataclass(frozen=True)
class DomainConfig:
    """Periodic interval [-L, L) with ``cells`` grid points / mesh cells.

    The FEniCSx solver can extrude it into a periodic strip (dim 2) or slab (dim 3) of
    transverse size ``width`` with ``cross_cells`` cells across, made of ``cell``
    "simplex" (triangles/tetrahedra) or "tensor" (quadrilaterals/hexahedra) cells.
    ``periodic = false`` (FEniCSx ``run`` only): the column [0, L] (2D/3D: the box
    [0, L] x [0, width]^(dim-1)) with the face conditions of ``[boundary]`` and ``[load]``.
    """

    L: float = 10.0
    cells: int = 256
    dim: int = 1
    cell: str = "simplex"
    width: float = 1.0
    cross_cells: int = 2
    periodic: bool = True

    def __post_init__(self):
        _require_finite("domain", self)
        _require(self.L > 0.0, "domain", "L", self.L, "must be > 0")
        least = 8 if self.dim == 1 else 2
        _require(self.cells >= least, "domain", "cells", self.cells, f"must be an integer >= {least} (dim = {self.dim})")
        _require(self.dim in (1, 2, 3), "domain", "dim", self.dim, "must be 1, 2 or 3")
        _require_choice("domain", "cell", self.cell, CELL_KINDS)
        _require(self.width > 0.0, "domain", "width", self.width, "must be > 0")
        _require(self.cross_cells >= 2, "domain", "cross_cells", self.cross_cells, "must be an integer >= 2")

FACE_KINDS = ("fixed", "loaded", "drained", "support", "free_slip", "plate")
FACES_1D = ("left", "right")
FACES_2D = FACES_1D + ("bottom", "top")
FACES_3D = FACES_2D + ("back", "front")
PRESSURE_FACES = ("loaded", "drained", "support")  # faces where the pore pressure is prescribed


def column_faces(dim: int) -> tuple[str, ...]:
    """The faces of the column of dimension ``dim``."""
    return {1: FACES_1D, 2: FACES_2D, 3: FACES_3D}[dim]


@dataclasses.dataclass(frozen=True)
class BoundaryConfig:
    """Face conditions of the column ([domain] periodic = false).

    Faces: ``left`` (x = 0) and ``right`` (x = L); in 2D/3D ``bottom``/``top`` (y = 0, width)
    and in 3D ``back``/``front`` (z = 0, width); ``sides`` sets every lateral face at once.
    Kinds:

    - "fixed": the solid anchored (u_s = 0, X = x), impermeable (u_f . n = 0);
    - "loaded": drained (pore pressure 0) with the compressive normal traction [load] traction
      on the skeleton;
    - "drained": pore pressure 0, no load;
    - "support": a rigid permeable support (a filter): the solid anchored, drained;
    - "free_slip": no normal motion of either phase, no tangential traction;
    - "plate": a rigid, frictionless, impermeable plate carrying the total force [load] force
      (one face).

    The pore pressure is the multiplier mu (doubly incompressible) or p = dV/dg (compressible
    matrix); on the ``left`` face it is [load] pressure_drop when that is set.
    Unset faces: left "fixed", right "drained", lateral faces "free_slip".
    """

    left: str = ""
    right: str = ""
    sides: str = ""
    bottom: str = ""
    top: str = ""
    back: str = ""
    front: str = ""

    def __post_init__(self):
        for face in ("left", "right", "sides") + FACES_3D[2:]:
            value = getattr(self, face)
            if value:
                _require_choice("boundary", face, value, FACE_KINDS)

    def given(self) -> dict[str, str]:
        """The faces set in the file (``sides`` not expanded)."""
        names = ("left", "right", "sides") + FACES_3D[2:]
        return {name: getattr(self, name) for name in names if getattr(self, name)}

    def kinds(self, dim: int) -> dict[str, str]:
        """Face -> kind for a column of dimension ``dim``, ``sides`` expanded, defaults filled in."""
        faces = column_faces(dim)
        out = {"left": self.left or "fixed", "right": self.right or "drained"}
        for face in faces[2:]:
            out[face] = getattr(self, face) or self.sides or "free_slip"
        return out

    def check(self, dim: int) -> None:
        """Refuse faces the dimension does not have, a face given twice and a plate on several faces."""
        faces = column_faces(dim)
        for face, kind in self.given().items():
            lateral = face == "sides" or face in FACES_3D[2:]
            _require(face in faces or (face == "sides" and dim > 1), "boundary", face, kind,
                     f"the {dim}D column has the faces {', '.join(faces)}"
                     + (" (and 'sides' for all lateral faces)" if dim > 1 else ""))
            if lateral and face != "sides" and self.sides:
                raise ConfigError(f"[boundary] {face} = {kind!r}: two kinds for the face {face!r} "
                                  f"(sides = {self.sides!r} sets it too); give one")
        _require(self.sides != "plate", "boundary", "sides", self.sides,
                 "a plate is one rigid face: give it to one face (e.g. top = 'plate')")


@dataclasses.dataclass(frozen=True)
class LoadConfig:
    """Loads on the column's faces (units of the elastic modulus, per unit area or thickness).

    traction: compressive normal traction on the skeleton at the "loaded" faces (positive =
    compression). force: total compressive force on the "plate" (2D: per unit thickness;
    1D: per unit area). pressure_drop: pore pressure on the ``left`` face (drained or support),
    the other drained faces being at 0 (flow through the column). ramp: the loads rise smoothly
    as (1 - cos(pi t / ramp)) / 2 over ``ramp``, then stay (0: applied at t = 0).
    """

    traction: float = 0.0
    force: float = 0.0
    pressure_drop: float = 0.0
    ramp: float = 0.0

    def __post_init__(self):
        _require_finite("load", self)
        _require(self.ramp >= 0.0, "load", "ramp", self.ramp, "must be >= 0 (0: the load is applied at t = 0)")


@dataclasses.dataclass(frozen=True)
class TimeConfig:
    """End time and time step (dimensionless time).

    dt: the step of fixed-step solvers, the first step when ``adaptive``.
    scheme (FEniCSx): "midpoint", the implicit midpoint rule (conserves momentum to round-off
    and does not damp the elastic waves), or "bdf2", L-stable BDF2 (damps the stiff modes of
    quasi-static runs, dt much larger than the elastic time); :mod:`porodolfinx.schemes`.
    adaptive (FEniCSx): step doubling; a step is accepted when the Richardson estimate
    |w(dt/2, dt/2) - w(dt)| / 3 <= tolerance |w|; rejected or failed steps are retried with
    a smaller dt at most ``max_retries`` times, never below ``dt_min``.
    substep_levels (FEniCSx, fixed steps): a step that fails (Newton, a linear solve, a state
    out of range) is retried as 2, 3, ..., substep_levels + 1 substeps down to
    dt / 2**substep_levels, ending at the same time (:func:`porodolfinx.timestepping.substep_sizes`);
    0: a failed step stops the run.
    """

    t_end: float = 20.0
    dt: float = 0.01
    adaptive: bool = False
    tolerance: float = 1e-5
    dt_min: float = 1e-8
    max_retries: int = 8
    substep_levels: int = 3
    scheme: str = "midpoint"

    def __post_init__(self):
        _require_finite("time", self)
        _require_choice("time", "scheme", self.scheme, TIME_SCHEMES)
        _require(self.t_end > 0.0, "time", "t_end", self.t_end, "must be > 0")
        _require(self.dt > 0.0, "time", "dt", self.dt, "must be > 0")
        _require(self.t_end >= self.dt, "time", "t_end", self.t_end, f"must be >= dt = {self.dt!r}")
        _require(0.0 < self.tolerance < 1.0, "time", "tolerance", self.tolerance, "must satisfy 0 < tolerance < 1")
        _require(0.0 < self.dt_min <= self.dt, "time", "dt_min", self.dt_min, f"must satisfy 0 < dt_min <= dt = {self.dt!r}")
        _require(self.max_retries >= 1, "time", "max_retries", self.max_retries, "must be an integer >= 1")
        _require(isinstance(self.substep_levels, int) and 0 <= self.substep_levels <= 10, "time", "substep_levels",
                 self.substep_levels, "must be an integer from 0 to 10")


@dataclasses.dataclass(frozen=True)
class OutputConfig:
    """Time between saved outputs (the first output is at t = 0); checkpoint_every: steps
    between checkpoints of the FEniCSx solver (0: only when a run stops early, and by wall time;
    with adaptive steps, a checkpoint at every output time); checkpoint_minutes: wall time between
    checkpoints where checkpoint_every is 0 (10; 0: none)."""

    interval: float = 0.1
    checkpoint_every: int = 0
    checkpoint_minutes: float = 10.0

    def __post_init__(self):
        _require_finite("output", self)
        _require(self.interval > 0.0, "output", "interval", self.interval, "must be > 0")
        _require(self.checkpoint_every >= 0, "output", "checkpoint_every", self.checkpoint_every,
                 "must be an integer >= 0 (0: only when the run stops early)")
        _require(math.isfinite(self.checkpoint_minutes) and self.checkpoint_minutes >= 0, "output",
                 "checkpoint_minutes", self.checkpoint_minutes, "must be >= 0 (0: no checkpoints by wall time)")


@dataclasses.dataclass(frozen=True)
class InitialConfig:
    """Initial state. "rest": undeformed and at rest (the paper's runs).

    "gaussian": xi(0,x) = amplitude exp(-x^2/width^2), at rest.
    "mode":     xi(0,x) = amplitude cos(pi mode x / L), at rest.
    The fluid label follows phi = -(1-g0)/g0 xi in the doubly incompressible model
    (so that (1-g0) X + g0 Y = x, `Lagr_var_connect`) and phi = 0 otherwise.
    """

    kind: str = "rest"
    amplitude: float = 0.0
    width: float = 1.0
    mode: int = 1

    def __post_init__(self):
        _require_finite("initial", self)
        _require_choice("initial", "kind", self.kind, INITIAL_KINDS)
        _require(self.width > 0.0, "initial", "width", self.width, "must be > 0")
        _require(self.mode >= 1, "initial", "mode", self.mode, "must be an integer >= 1")


@dataclasses.dataclass(frozen=True)
class ReducedConfig:
    """Method-of-lines settings of the reduced 1D solver.

    derivative: "central" (the paper's second-order differences, `derivs_XY`) or
                "spectral" (FFT, for a high-accuracy reference).
    integrator: a scipy.integrate.solve_ivp method. DOP853 (explicit, 8th order) is the
                default; LSODA (the paper's) is available but its stiffness heuristic
                switches to dense implicit steps once waves have decayed, ~50x slower here.
    rtol, atol: integrator tolerances.
    min_stretch: the run stops (keeping what was computed) once min(X_x, Y_x)
                falls below this value, i.e. when the solution loses regularity.
    """

    derivative: str = "spectral"
    integrator: str = "DOP853"
    rtol: float = 1e-8
    atol: float = 1e-10
    min_stretch: float = 0.05

    def __post_init__(self):
        _require_finite("reduced", self)
        _require_choice("reduced", "derivative", self.derivative, DERIVATIVE_KINDS)
        _require_choice("reduced", "integrator", self.integrator, INTEGRATORS)
        _require(0.0 < self.rtol < 1.0, "reduced", "rtol", self.rtol, "must satisfy 0 < rtol < 1")
        _require(self.atol > 0.0, "reduced", "atol", self.atol, "must be > 0")
        _require(0.0 < self.min_stretch < 1.0, "reduced", "min_stretch", self.min_stretch,
                 "must satisfy 0 < min_stretch < 1")


@dataclasses.dataclass(frozen=True)
class FemConfig:
    """FEniCSx discretisation.

    degree m: labels (xi, phi) and velocities are P_m, the multiplier (mu, or the
    projected pressure p of the compressible model) P_(m-1): a Taylor-Hood pair
    (inf-sup stable for m >= 2). Labels and velocities share one space on purpose: a
    richer velocity space has element-scale modes that the label transport does not
    see, which the elastic force drives with no restoring force (measured: 35% error
    in u_s at 512 cells with P4 velocities and P2 labels, although xi converged).
    quadrature_degree: 0 chooses 3 m (benchmarks/results/quadrature.md).
    """

    degree: int = 2
    quadrature_degree: int = 0

    def __post_init__(self):
        _require(2 <= self.degree <= 4, "fem", "degree", self.degree, "must be an integer from 2 to 4")
        _require(self.quadrature_degree >= 0, "fem", "quadrature_degree", self.quadrature_degree,
                 "must be an integer >= 0 (0: automatic)")


@dataclasses.dataclass(frozen=True)
class SolverConfig:
    """Newton and linear solver of the FEniCSx time stepper.

    Newton stops when |residual| <= atol or |increment| <= rtol |state|; the defaults are
    near round-off so that the conserved quantities hold to 1e-10 over long runs.
    linear_solver "mumps": direct LU; "block": FGMRES with the field-split block
    preconditioner of :mod:`porodolfinx.preconditioner` (AMG on the blocks; relative
    tolerance 1e-8, scales to 3D); "petsc_options": only what is set under the PETSc
    options prefix ``prefix`` (e.g. from the command line). The Newton solver's options sit
    under ``prefix + "newton_"``; any of the defaults can be overridden there.
    reuse_jacobian: keep the factorised Jacobian across iterations and steps while Newton
    still gains a factor ``1 / reuse_contraction`` per iteration (modified Newton; the
    converged solution is the same, each iteration is a back-substitution).
    reuse_preconditioner (block solver): keep the preconditioning matrix and its set-up (the
    AMG hierarchies) across Newton iterations and steps while the Jacobian itself is
    assembled afresh (Newton stays quadratic); rebuilt when dt changes, when a solve
    takes more than twice the Krylov iterations of the first solve after the set-up, or
    when a solve fails (then the solve is retried once).
    linear_rtol (block solver): the Krylov solve's relative tolerance. Newton still stops on
    its own residual tolerance, so a looser one (an inexact Newton) costs no accuracy, only
    Newton iterations once it no longer contracts them. The solve also stops at an absolute
    0.3 atol (:data:`porodolfinx.preconditioner.LINEAR_ATOL_FRACTION`), and solves down to it
    where the relative target alone would leave Newton's residual just above atol.
    """

    atol: float = 1e-16
    rtol: float = 1e-13
    max_iterations: int = 20
    linear_solver: str = "mumps"
    prefix: str = "porodolfinx_"
    reuse_jacobian: bool = False
    reuse_contraction: float = 0.25
    reuse_preconditioner: bool = False
    linear_rtol: float = 1e-8

    def __post_init__(self):
        _require_finite("solver", self)
        _require(0.0 < self.linear_rtol < 1.0, "solver", "linear_rtol", self.linear_rtol,
                 "must satisfy 0 < linear_rtol < 1")
        _require(self.atol > 0.0, "solver", "atol", self.atol, "must be > 0")
        _require(self.rtol > 0.0, "solver", "rtol", self.rtol, "must be > 0")
        _require(self.max_iterations >= 1, "solver", "max_iterations", self.max_iterations, "must be >= 1")
        _require_choice("solver", "linear_solver", self.linear_solver, LINEAR_SOLVERS)
        _require(0.0 < self.reuse_contraction < 1.0, "solver", "reuse_contraction", self.reuse_contraction,
                 "must satisfy 0 < reuse_contraction < 1")
        _require(self.prefix.endswith("_") and self.prefix.replace("_", "").isalnum(), "solver", "prefix",
                 self.prefix, "must be letters/digits ending in '_'")


class SectionedConfig:
    """Shared by the root configuration dataclasses: their sections (the fields), a dict view
    and section-wise replace."""

    @classmethod
    def sections(cls) -> dict[str, type]:
        """TOML section name -> section dataclass, in the order of the fields."""
        hints = typing.get_type_hints(cls)
        return {field.name: hints[field.name] for field in dataclasses.fields(cls)}

    def to_dict(self) -> dict[str, dict]:
        return dataclasses.asdict(self)

    def replace(self, **sections: dict):
        """A copy with some keys changed, e.g. ``cfg.replace(model={"K": 0.0})``."""
        updated = {name: dataclasses.replace(getattr(self, name), **values) for name, values in sections.items()}
        return dataclasses.replace(self, **updated)


@dataclasses.dataclass(frozen=True)
class StepperConfig(SectionedConfig):
    """The core tree: the sections the time stepper and the model read (``model``, ``time``, ``fem``,
    ``solver``), nondimensional. Every scenario's configuration root owns its other sections: a
    root may have these four itself and be passed to the stepper as it is (``porodolfinx run``'s
    :class:`Config`, ``porodolfinx cryer``'s :class:`porodolfinx.cryer.CryerConfig`), or derive
    them from its own physics (the sneeze's physical units: :func:`porodolfinx.sneeze.stepper_config`)."""

    model: ModelConfig = ModelConfig()
    time: TimeConfig = TimeConfig()
    fem: FemConfig = FemConfig()
    solver: SolverConfig = SolverConfig()


@dataclasses.dataclass(frozen=True)
class Config(SectionedConfig):
    """The configuration of ``porodolfinx run`` and ``reduced1d`` (one file drives both 1D solvers):
    the core tree's sections (:class:`StepperConfig`) with those of its scenarios, the periodic
    box (``domain``, ``muscle``, ``initial``), the column (``boundary``, ``load``) and the reduced
    solver (``reduced``)."""

    model: ModelConfig = ModelConfig()
    muscle: MuscleConfig = MuscleConfig()
    domain: DomainConfig = DomainConfig()
    time: TimeConfig = TimeConfig()
    output: OutputConfig = OutputConfig()
    initial: InitialConfig = InitialConfig()
    reduced: ReducedConfig = ReducedConfig()
    fem: FemConfig = FemConfig()
    solver: SolverConfig = SolverConfig()
    boundary: BoundaryConfig = BoundaryConfig()
    load: LoadConfig = LoadConfig()

    def __post_init__(self):
        _require(self.output.interval <= self.time.t_end, "output", "interval", self.output.interval,
                 f"must be <= [time] t_end = {self.time.t_end!r}")
        if self.muscle.kind == "patch":
            _require(self.domain.dim >= 2, "muscle", "kind", self.muscle.kind,
                     "'patch' needs a 2D or 3D domain ([domain] dim = 2 or 3)")
        axisymmetric = self.model.coordinates == "axisymmetric"
        if axisymmetric:
            _require(self.domain.dim == 2, "model", "coordinates", self.model.coordinates,
                     f"needs [domain] dim = 2 (the (r, z) half-plane), got dim = {self.domain.dim}")
        if self.muscle.fibre:
            # axisymmetric: (a_r, a_z, a_theta), the hoop direction included
            components = 3 if axisymmetric else self.domain.dim
            _require(len(self.muscle.fibre) == components, "muscle", "fibre", list(self.muscle.fibre),
                     f"must have {components} component(s)" + (", (r, z, theta)" if axisymmetric else ", the [domain] dim"))
        if self.initial.kind == "mode":
            _require(2 * self.initial.mode < self.domain.cells, "initial", "mode", self.initial.mode,
                     f"must be < cells/2 = {self.domain.cells // 2} to be resolved")
        self._check_column()

    def _check_column(self) -> None:
        """Face conditions and loads need the column; each load needs a face that carries it."""
        loads = {key: value for key, value in dataclasses.asdict(self.load).items() if key != "ramp" and value}
        if self.domain.periodic:
            for face, kind in self.boundary.given().items():
                raise ConfigError(f"[boundary] {face} = {kind!r}: the domain is periodic, it has no faces; "
                                  "set [domain] periodic = false for the column")
            for key, value in loads.items():
                raise ConfigError(f"[load] {key} = {value!r}: a load needs faces, and the domain is periodic; "
                                  "set [domain] periodic = false for the column")
            return
        self.boundary.check(self.domain.dim)
        kinds = self.boundary.kinds(self.domain.dim)
        carriers = {"traction": ("loaded",), "force": ("plate",), "pressure_drop": ("drained", "support", "loaded")}
        for key, value in loads.items():
            faces = [face for face, kind in kinds.items() if kind in carriers[key]]
            if key == "pressure_drop":
                _require(kinds["left"] in carriers[key], "load", key, value,
                         f"needs the left face drained, loaded or support (it is {kinds['left']!r})")
                faces = [face for face in faces if face != "left"]
            _require(bool(faces), "load", key, value,
                     f"no face carries it: needs a face of kind {' or '.join(map(repr, carriers[key]))}"
                     + (" besides the left one" if key == "pressure_drop" else ""))
        for face, kind in kinds.items():
            if kind == "loaded":
                _require(self.load.traction != 0.0, "boundary", face, kind,
                         "a loaded face needs [load] traction (nonzero); use 'drained' for no load")
        plates = [face for face, kind in kinds.items() if kind == "plate"]
        _require(len(plates) <= 1, "boundary", plates[-1] if plates else "", "plate",
                 f"one plate face at most (given: {', '.join(plates)})")




def _suggest(name: str, choices) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _coerce(section: str, key: str, value, annotation: str):
    """Check the TOML value against the field type; ints are accepted for floats."""
    if annotation == "float":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        _require(ok, section, key, value, "must be a number")
        return float(value)
    if annotation == "int":
        ok = isinstance(value, int) and not isinstance(value, bool)
        _require(ok, section, key, value, "must be an integer")
        return value
    if annotation == "bool":
        _require(isinstance(value, bool), section, key, value, "must be true or false")
        return value
    if annotation == "str":
        _require(isinstance(value, str), section, key, value, "must be a string")
        return value
    if annotation == "tuple":
        ok = isinstance(value, list) and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)
        _require(ok, section, key, value, "must be an array of numbers, e.g. [1.0, 1.0]")
        return tuple(float(c) for c in value)
    raise TypeError(f"unsupported config field type {annotation!r}")


def _build_section(name: str, cls: type, values: dict):
    if not isinstance(values, dict):
        raise ConfigError(f"[{name}]: must be a table of keys, got {values!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(f"[{name}] {key}: unknown key{_suggest(key, fields)}; "
                              f"allowed keys: {', '.join(sorted(fields))}")
        kwargs[key] = _coerce(name, key, value, hints[key].__name__)
    return cls(**kwargs)


def config_from_dict(data: dict, root: type = Config):
    """Validate a nested dict (as parsed from TOML) into ``root`` (default :class:`Config`)."""
    sections = root.sections()
    for name in data:
        if name not in sections:
            raise ConfigError(f"[{name}]: unknown section{_suggest(name, sections)}; "
                              f"allowed sections: {', '.join(sections)}")
    built = {name: _build_section(name, cls, data.get(name, {})) for name, cls in sections.items()}
    return root(**built)


def load_toml(path: str | Path | None) -> dict:
    """The tables of a TOML file (``None``: no file, {}); a missing or malformed file is a
    :class:`ConfigError`."""
    if path is None:
        return {}
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r}: does not exist")
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"config file {str(path)!r}: not valid TOML ({err})") from None


def load_config(path: str | Path | None, root: type = Config):
    """Read and validate a TOML configuration file; ``None`` gives the defaults."""
    if path is None:
        return root()
    return config_from_dict(load_toml(path), root)


def _toml_value(value) -> str:
    if isinstance(value, bool):  # before int: bool is an int
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return str(value)


def dumps_toml(cfg) -> str:
    """The resolved configuration, every default filled in, as TOML text."""
    lines = ["# resolved porodolfinx configuration (all defaults filled in)"]
    for name, values in cfg.to_dict().items():
        lines.append(f"\n[{name}]")
        lines.extend(f"{key} = {_toml_value(value)}" for key, value in values.items())
    return "\n".join(lines) + "\n"
