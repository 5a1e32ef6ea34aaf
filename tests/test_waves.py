"""Small oblique plane waves on periodic boxes in 2D and 3D, both models, against the dispersion
relation of the linearised equations derived by hand (independently of the weak form).

Linearised about rest (no muscle), with xi = Xi(t) e cos(k.x), u = U(t) e cos(k.x) and the multiplier or
pressure ~ sin(k.x), the equations of docs/formulation.md, section 2 give per mode (rho_s0 the matrix
density per mixture volume, M_L = alpha + 2 (d-1)/d shear the longitudinal modulus):

* transverse (e perpendicular to k; the constraint and p drop out):
      Xi' = -U_s,  rho_f g0 U_f' = K (U_s - U_f),  rho_s0 U_s' = shear k^2 Xi + K (U_f - U_s);
* longitudinal, doubly incompressible (g0 U_f + (1-g0) U_s = 0 eliminates mu):
      m Xi'' + (K/g0) Xi' + g0 M_L k^2 Xi = 0,   m = g0 rho_s0 + (1-g0)^2 rho_f
  (the telegraph equation of docs/formulation.md, section 3 with M_L for alpha);
* longitudinal, compressible matrix (p = -beta k (g0 Phi + (1-g0) Xi), the pore term of the
  potential adds -p I to sigma_e):
      Xi' = -U_s,  Phi' = -U_f,  rho_f g0 U_f' = -g0 k P + K (U_s - U_f),
      rho_s0 U_s' = -(1-g0) k P + M_L k^2 Xi + K (U_f - U_s).

The eigenvalues -delta +- i omega of these systems are the waves' damping rates and
frequencies. The simulation's mode amplitude a_n = int xi . e cos(k.x) / int cos^2(k.x) is a
sum of a few discrete modes z^n; a Prony fit of the recurrence they satisfy gives the z, and
lambda = (2/dt)(z - 1)/(z + 1) undoes the implicit midpoint rule's Cayley map exactly for a
linear system (the constraint at t^{n+1} and the multiplier at the midpoint are the midpoint
rule on the constrained system), so what is compared is the space discretisation's dispersion.
Frequency and damping must agree within 1 %. A doubled shear term, a wrong friction factor or
a wrong sign of a pressure coupling moves them by far more.
"""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh

from porodolfinx.config import Config
from porodolfinx.forms import Fields
from porodolfinx.muscle import LabelMuscle
from porodolfinx.timestepping import TimeStepper

MATERIAL = dict(g0=0.5, rho_f=1.0, rho_s0=1.0, K=1.0, alpha=1.0, beta=1.0, shear=0.5)
AMPLITUDE = 1e-4
QUADRATURE = 4  # exact for the linearised P2 forms on affine cells; the nonlinear remainder is O(AMPLITUDE)
# 2D: oblique, along the diagonal of the unit square (isotropy of the discrete operator);
# 3D: along x through a thin periodic bar, the moduli's dependence on d = 3. (The oblique 3D wave
# needs 12 x 12 x 2 cells, 38k unknowns and 3-5 minutes a case on 2 cores: benchmarks/plane_waves.py.)
BOX = {2: ([-0.5, 0.0], [0.5, 1.0], [16, 16]), 3: ([-0.5, 0.0, 0.0], [0.5, 0.25, 0.25], [12, 2, 2])}
WAVE_NUMBER = {2: 2 * np.pi * np.array([1.0, 1.0]), 3: 2 * np.pi * np.array([1.0, 0.0, 0.0])}


def modal_matrix(kind: str, polarisation: str, d: int) -> np.ndarray:
    """The linear ODE system z' = A z of one mode (see the module docstring); z[0] = Xi."""
    g0, rho_f, rho_s0, K = (MATERIAL[k] for k in ("g0", "rho_f", "rho_s0", "K"))
    alpha, beta, shear = MATERIAL["alpha"], MATERIAL["beta"], MATERIAL["shear"]
    k = np.linalg.norm(WAVE_NUMBER[d])
    M_L = alpha + 2 * (d - 1) / d * shear
    mf, ms = rho_f * g0, rho_s0
    if polarisation == "transverse":  # z = (Xi, U_f, U_s)
        return np.array([[0.0, 0.0, -1.0],
                         [0.0, -K / mf, K / mf],
                         [shear * k ** 2 / ms, K / ms, -K / ms]])
    if kind == "doubly_incompressible":  # z = (Xi, Xi')
        m = g0 * rho_s0 + (1 - g0) ** 2 * rho_f
        return np.array([[0.0, 1.0], [-g0 * M_L * k ** 2 / m, -K / (g0 * m)]])
    # compressible matrix, z = (Xi, Phi, U_f, U_s), k P = -beta k^2 (g0 Phi + (1-g0) Xi)
    kP = -beta * k ** 2 * np.array([1 - g0, g0, 0.0, 0.0])
    fluid = (-g0 * kP + K * np.array([0, 0, -1.0, 1.0])) / mf
    solid = (-(1 - g0) * kP + M_L * k ** 2 * np.array([1.0, 0, 0, 0]) + K * np.array([0, 0, 1.0, -1.0])) / ms
    return np.array([[0, 0, 0, -1.0], [0, 0, -1.0, 0], fluid, solid])


def the_wave(A: np.ndarray) -> complex:
    """The eigenvalue -delta + i omega of the wave (the slowest-decaying oscillating one)."""
    values = np.linalg.eigvals(A)
    oscillating = values[values.imag > 1e-8]
    return oscillating[np.argmax(oscillating.real)]


def periodic_box(d: int, comm):
    lower, upper, cells = BOX[d]
    if d == 2:
        msh = mesh.create_rectangle(comm, [np.array(lower), np.array(upper)], cells, mesh.CellType.triangle)
    else:
        msh = mesh.create_box(comm, [np.array(lower), np.array(upper)], cells, mesh.CellType.tetrahedron)
    upper, length = np.array(upper), np.array(upper) - np.array(lower)

    def slave(x):
        return np.any([np.isclose(x[i], upper[i]) for i in range(d)], axis=0)

    def master(x):
        out = x.copy()
        for i in range(d):
            out[i] = np.where(np.isclose(x[i], upper[i]), x[i] - length[i], x[i])
        return out

    pin = [0.0] + [0.5 * u for u in upper[1:]]  # an interior vertex, off every periodic face
    return msh, (slave, master), pin


def simulate(kind: str, polarisation: str, d: int, comm, periods: float = 1.25, per_period: int = 8):
    """(dt, a_n): the mode amplitude after every step, from the mode at rest."""
    wave = the_wave(modal_matrix(kind, polarisation, d))
    dt = 2 * np.pi / wave.imag / per_period
    steps = int(round(periods * per_period))
    cfg = Config().replace(model=dict(kind=kind, **MATERIAL), muscle=dict(kind="none"), domain=dict(dim=d),
                           fem=dict(quadrature_degree=QUADRATURE),
                           time=dict(t_end=steps * dt, dt=dt), output=dict(interval=steps * dt),
                           solver=dict(reuse_jacobian=True, atol=1e-10 * AMPLITUDE, rtol=1e-7))
    msh, periodic, pin = periodic_box(d, comm)
    stepper = TimeStepper(cfg, msh, [periodic], pin_point=pin, muscle=LabelMuscle(cfg.muscle, cfg.domain, msh))
    kvec = WAVE_NUMBER[d]
    n_hat = kvec / np.linalg.norm(kvec)
    if polarisation == "longitudinal":
        e = n_hat
    else:  # in the x-y plane in 2D, along z in 3D
        e = np.array([-n_hat[1], n_hat[0]]) if d == 2 else np.array([0.0, 0.0, 1.0])
    stepper.set_initial("xi", lambda x: AMPLITUDE * np.outer(e, np.cos(kvec @ x[:d])))
    x = ufl.SpatialCoordinate(msh)
    mode = ufl.cos(sum(kvec[i] * x[i] for i in range(d)))
    projection = fem.form(ufl.dot(Fields.of(stepper.w).xi, ufl.as_vector(e.tolist())) * mode * stepper.model.dx)
    norm = stepper.integral(fem.form(mode ** 2 * stepper.model.dx))
    amplitudes = [stepper.integral(projection) / norm]
    for _ in range(steps):
        stepper.step()
        amplitudes.append(stepper.integral(projection) / norm)
    return dt, np.array(amplitudes)


def prony(dt: float, samples: np.ndarray, order: int) -> np.ndarray:
    """The continuous eigenvalues of ``order`` modes fitted to the samples of a midpoint-rule run."""
    rows = np.array([samples[i:i + order] for i in range(len(samples) - order)])
    coefficients = np.linalg.lstsq(rows, -samples[order:], rcond=None)[0]
    z = np.roots(np.concatenate([[1.0], coefficients[::-1]]))
    return 2 / dt * (z - 1) / (z + 1)


CASES = [("doubly_incompressible", "longitudinal", 2), ("doubly_incompressible", "transverse", 2),
         ("compressible_matrix", "longitudinal", 2), ("compressible_matrix", "transverse", 2),
         ("doubly_incompressible", "longitudinal", 3), ("doubly_incompressible", "transverse", 3),
         ("compressible_matrix", "longitudinal", 3)]


@pytest.mark.parametrize("kind, polarisation, d", CASES)
def test_plane_wave_frequency_and_damping(kind, polarisation, d, comm):
    A = modal_matrix(kind, polarisation, d)
    exact = the_wave(A)
    dt, samples = simulate(kind, polarisation, d, comm)
    fitted = prony(dt, samples, len(A))
    wave = fitted[np.argmin(np.abs(fitted - exact))]
    omega_error = abs(wave.imag - exact.imag) / exact.imag
    delta_error = abs(wave.real - exact.real) / abs(exact.real)
    if comm.rank == 0:
        print(f"{kind} {polarisation} {d}D: omega {exact.imag:.5f} (computed {wave.imag:.5f}, {omega_error:.2e}), "
              f"delta {-exact.real:.5f} (computed {-wave.real:.5f}, {delta_error:.2e})")
    assert omega_error < 0.01 and delta_error < 0.01
