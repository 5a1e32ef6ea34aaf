"""Analytical solutions of the classical poroelastic benchmarks, in the model's parameters.

Independent references for the column scenario (:mod:`porodolfinx.column`): they use numpy and
scipy only, none of the FEniCSx code. All are for small strain (the linearised model):

* :func:`biot_parameters`: the linearised model as a Biot medium. For V = `_sp_potential_0` and
  its frame-indifferent form (:class:`porodolfinx.potentials.PaperPotential`) the linearised
  total stress is sigma = alpha tr(eps) I + 2 shear dev(eps) - p I, so: drained bulk modulus
  alpha (in d dimensions), shear modulus ``shear``, Biot coefficient 1, Biot modulus M = beta
  (compressible matrix; p = dV/dg = -beta (g0 div w + (1-g0) div u) for displacements u, w of the
  solid and the fluid) or M = infinity (doubly incompressible, p = mu), mobility
  k = g0^2 / K (Darcy: g0 (u_f - u_s) = -(g0^2 / K) grad p).
* :class:`Terzaghi`: 1D consolidation of a column, drained loaded top, impermeable fixed
  bottom (Terzaghi 1923; Biot 1941; Wang, Theory of Linear Poroelasticity, 2000, section 6.2):
  (1/M + 1/M_oed) p_t = k p_xx + T'(t)/M_oed, so c_v = k / (1/M + 1/M_oed) and the undrained
  pore pressure is B T with B = (1/M_oed) / (1/M + 1/M_oed). Doubly incompressible:
  c_v = g0^2 M_oed / K (DESIGN.md section 3), B = 1.
* :class:`Mandel`: a rectangle squeezed between rigid frictionless plates, drained at its free
  sides (Mandel 1953; the form of Cheng & Detournay 1988, Int. J. Numer. Anal. Meth. Geomech.
  12:551, and Abousleiman et al. 1996, Geotechnique 46:187), plane strain.
* :class:`Telegraph`: the column's linear dynamic response with inertia (DESIGN.md section 3:
  m xi_tt + (K/g0) xi_t - g0 alpha xi_xx = 0), and for the compressible matrix Biot's
  two-field system, by modal series integrated in time.
* :func:`steady_flow`: steady flow through a layer held by a permeable support, the
  nonlinear 1D steady state (constant or Kozeny-Carman friction), by quadrature.

Loads with a ramp (``ramp`` > 0) rise as (1 - cos(pi t / ramp)) / 2: every step solution is
superposed by Duhamel's integral, in closed form for each exponential mode.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy import integrate, optimize


# -- the load history -------------------------------------------------------------------
def load_fraction(t, ramp: float):
    """(1 - cos(pi t / ramp)) / 2 for t < ramp, then 1 (ramp 0: a step at t = 0)."""
    t = np.asarray(t, dtype=float)
    if ramp == 0.0:
        return np.ones_like(t)
    return np.where(t >= ramp, 1.0, 0.5 * (1 - np.cos(np.pi * np.clip(t, 0.0, ramp) / ramp)))


def ramped_exponential(rate, t, ramp: float):
    """Duhamel's integral of the load rate with a decaying mode: int_0^t exp(-rate (t - s)) f'(s) ds
    for the load fraction f of :func:`load_fraction` (a step: exp(-rate t))."""
    rate = np.asarray(rate, dtype=float)
    t = np.asarray(t, dtype=float)
    if ramp == 0.0:
        return np.exp(-rate * t)
    omega = np.pi / ramp
    m = np.minimum(t, ramp)
    # f'(s) = omega / 2 sin(omega s); int_0^m exp(rate s) sin(omega s) ds in closed form, kept finite
    num = np.exp(-rate * (t - m)) * (rate * np.sin(omega * m) - omega * np.cos(omega * m)) + omega * np.exp(-rate * t)
    return 0.5 * omega * num / (rate ** 2 + omega ** 2)


# -- the linearised model as a Biot medium --------------------------------------------
@dataclasses.dataclass(frozen=True)
class BiotParameters:
    """Drained bulk modulus in d dimensions, shear modulus, Biot modulus (inf: incompressible
    constituents) and mobility k = g0^2 / K; the Biot coefficient is 1."""

    bulk: float
    shear: float
    biot_modulus: float
    mobility: float
    dim: int

    @property
    def lame(self) -> float:
        """lambda = bulk - 2 shear / d (in plane strain the 3D lambda of the same material)."""
        return self.bulk - 2.0 * self.shear / self.dim

    @property
    def oedometric(self) -> float:
        """Constrained (1D strain) modulus lambda + 2 G."""
        return self.lame + 2.0 * self.shear

    def poisson(self, undrained: bool = False) -> float:
        lam = self.lame + (self.biot_modulus if undrained else 0.0)
        if math.isinf(lam):
            return 0.5
        return lam / (2.0 * (lam + self.shear))

    @property
    def skempton(self) -> float:
        """B = M / (K_3D + M), K_3D = lambda + 2 G / 3 (1 for incompressible constituents)."""
        if math.isinf(self.biot_modulus):
            return 1.0
        return self.biot_modulus / (self.lame + 2.0 * self.shear / 3.0 + self.biot_modulus)

    @property
    def storage_oedometric(self) -> float:
        """1/M + 1/M_oed: the storage of the 1D-strain consolidation equation."""
        return 1.0 / self.biot_modulus + 1.0 / self.oedometric

    @property
    def consolidation_1d(self) -> float:
        """c_v = k / (1/M + 1/M_oed) (= g0^2 M_oed / K for incompressible constituents)."""
        return self.mobility / self.storage_oedometric


def biot_parameters(model, dim: int) -> BiotParameters:
    """The linearised model (``[model]`` section) as a Biot medium (module docstring)."""
    if model.friction != "constant" and model.K == 0.0:
        raise ValueError("the consolidation references need friction, [model] K > 0")
    modulus = math.inf if model.kind == "doubly_incompressible" else model.beta
    if modulus == 0.0:
        raise ValueError("the compressible matrix with beta = 0 has no pore pressure")
    shear = model.shear if dim > 1 else 0.0
    return BiotParameters(bulk=model.alpha, shear=shear, biot_modulus=modulus, mobility=model.g0 ** 2 / model.K,
                          dim=dim)


# -- Terzaghi ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Terzaghi:
    """The column [0, L]: impermeable fixed bottom x = 0, drained top x = L under the
    compressive load T f(t). Pore pressure p(x, t) = sum_n a_n(t) cos(M_n x / L),
    M_n = (2n + 1) pi / 2, a_n = B T 2 (-1)^n / M_n * (Duhamel factor); settlement
    s(t) = (T f(t) L - int_0^L p dx) / M_oed (positive: the top moved down)."""

    biot: BiotParameters
    L: float
    load: float
    ramp: float = 0.0
    terms: int = 400

    def _modes(self):
        n = np.arange(self.terms)
        M = (2 * n + 1) * np.pi / 2
        rates = self.biot.consolidation_1d * M ** 2 / self.L ** 2
        B = (1.0 / self.biot.oedometric) / self.biot.storage_oedometric
        return M, rates, B * self.load * 2 * (-1.0) ** n / M

    def pressure(self, x, t: float) -> np.ndarray:
        M, rates, amplitude = self._modes()
        factor = ramped_exponential(rates, t, self.ramp)
        return np.cos(np.outer(np.asarray(x, dtype=float), M) / self.L) @ (amplitude * factor)

    def settlement(self, t: float) -> float:
        M, rates, amplitude = self._modes()
        mean_pressure_integral = np.sum(amplitude * ramped_exponential(rates, t, self.ramp) * self.L * np.sin(M) / M)
        return float((self.load * load_fraction(t, self.ramp) * self.L - mean_pressure_integral) / self.biot.oedometric)

    def time_factor(self, t: float) -> float:
        """T_v = c_v t / L^2."""
        return self.biot.consolidation_1d * t / self.L ** 2


# -- Mandel -----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Mandel:
    """The quarter [0, a] x [0, b] of Mandel's sample: symmetry planes x = 0 and y = 0, drained
    traction-free side x = a, rigid plate y = b carrying the compressive force ``force`` per unit
    thickness over [0, a] (2F over the whole plate in the classical statement).

        p = 2 F B (1 + nu_u) / (3 a) sum_n sin(A_n) / (A_n - sin A_n cos A_n)
                (cos(A_n x / a) - cos A_n) exp(-A_n^2 c t / a^2)
        u_y(b) = b F / (G a) [-(1 - nu) / 2 + (1 - nu_u) sum_n sin A_n cos A_n / (A_n - sin A_n cos A_n)
                 exp(-A_n^2 c t / a^2)]

    with tan A_n = (1 - nu) / (nu_u - nu) A_n and c = k M (lambda + 2G) / (lambda_u + 2G).
    """

    biot: BiotParameters
    a: float
    b: float
    force: float
    ramp: float = 0.0
    terms: int = 200

    @property
    def consolidation(self) -> float:
        k, M, lam, G = self.biot.mobility, self.biot.biot_modulus, self.biot.lame, self.biot.shear
        if math.isinf(M):
            return k * (lam + 2 * G)
        return k * M * (lam + 2 * G) / (lam + M + 2 * G)

    def roots(self) -> np.ndarray:
        """A_n in ((n - 1/2) pi, n pi)... the positive roots of tan A = ratio A, ratio > 1."""
        nu, nu_u = self.biot.poisson(), self.biot.poisson(undrained=True)
        ratio = (1 - nu) / (nu_u - nu)

        def f(A):
            return math.sin(A) - ratio * A * math.cos(A)

        roots = []
        for n in range(self.terms):
            lo, hi = n * np.pi + 1e-12, n * np.pi + np.pi / 2 - 1e-12  # tan A / A rises from 1 to inf
            if n == 0:
                lo = 1e-6
            roots.append(optimize.brentq(f, lo, hi, xtol=1e-15))
        return np.array(roots)

    def _series(self):
        A = self.roots()
        rates = A ** 2 * self.consolidation / self.a ** 2
        return A, rates

    def initial_pressure(self) -> float:
        """The undrained pore pressure F B (1 + nu_u) / (3 a)."""
        return self.force * self.biot.skempton * (1 + self.biot.poisson(undrained=True)) / (3 * self.a)

    def pressure(self, x, t: float) -> np.ndarray:
        A, rates = self._series()
        weight = np.sin(A) / (A - np.sin(A) * np.cos(A)) * ramped_exponential(rates, t, self.ramp)
        x = np.asarray(x, dtype=float)
        shape = np.cos(np.outer(x, A) / self.a) - np.cos(A)
        return 2 * self.initial_pressure() * (shape @ weight)

    def plate_settlement(self, t: float) -> float:
        """Downward displacement of the plate, -u_y(b) (positive: compression)."""
        nu, nu_u = self.biot.poisson(), self.biot.poisson(undrained=True)
        G = self.biot.shear
        A, rates = self._series()
        series = np.sum(np.sin(A) * np.cos(A) / (A - np.sin(A) * np.cos(A)) * ramped_exponential(rates, t, self.ramp))
        drained = -(1 - nu) / 2 * load_fraction(t, self.ramp)
        return float(-self.b * self.force / (G * self.a) * (drained + (1 - nu_u) * series))

    def time_factor(self, t: float) -> float:
        return self.consolidation * t / self.a ** 2


# -- the column's waves -------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Telegraph:
    """Linear response of the column [0, L] (fixed impermeable bottom x = 0, drained top x = L
    loaded by T f(t)) with inertia, as modal series sin(k_n x), k_n = (n + 1/2) pi / L, after
    lifting the static strain -T f(t) x / alpha; each mode's ODE is integrated to rtol 1e-10.

    Doubly incompressible: the telegraph equation m u_tt + (K/g0) u_t = g0 alpha u_xx
    (m = g0 rho_s0 + (1-g0)^2 rho_f) for the solid displacement u (the fluid's is
    -(1-g0)/g0 u: no net flux through the fixed bottom). Compressible matrix: Biot's two
    fields u, w (fluid), p = -beta (g0 w_x + (1-g0) u_x),
        rho_f g0 w_tt = -g0 p_x + K (u_t - w_t),  rho_s0 u_tt = alpha u_xx - (1-g0) p_x + K (w_t - u_t).
    """

    model: object
    L: float
    load: float
    ramp: float
    terms: int = 160

    def _load(self, t):
        """T f, T f', T f'' at time t."""
        if self.ramp == 0.0 or t >= self.ramp:
            return self.load, 0.0, 0.0
        w = np.pi / self.ramp
        return (0.5 * self.load * (1 - math.cos(w * t)), 0.5 * self.load * w * math.sin(w * t),
                0.5 * self.load * w * w * math.cos(w * t))

    def _modes(self):
        """(k_n, the coefficients of x = sum proj_n sin(k_n x) on [0, L])."""
        n = np.arange(self.terms)
        k = (n + 0.5) * np.pi / self.L
        return k, 2 * (-1.0) ** n / (self.L * k ** 2)

    def _telegraph_rhs(self):
        """The doubly incompressible modes' first-order system (amplitudes, velocities)."""
        m = self.model
        g0, K, alpha = m.g0, m.K, m.alpha
        mass = g0 * m.rho_s0 + (1 - g0) ** 2 * m.rho_f
        k, proj = self._modes()

        def rhs(t, y):
            a, v = y[:self.terms], y[self.terms:]
            _, T1, T2 = self._load(t)
            # the lifting u_st = -T x / alpha: its inertia and friction move to the right-hand side
            force = (mass * T2 + K / g0 * T1) / alpha * proj
            return np.concatenate([v, (force - K / g0 * v - g0 * alpha * k ** 2 * a) / mass])

        return rhs

    def _biot_rhs(self):
        """The compressible matrix's modes: (u, w) amplitudes and velocities."""
        m = self.model
        g0, K, alpha, beta = m.g0, m.K, m.alpha, m.beta
        k, proj = self._modes()
        inertia = np.array([[m.rho_s0, 0.0], [0.0, m.rho_f * g0]])
        friction = K * np.array([[1.0, -1.0], [-1.0, 1.0]])
        coupling = np.array([[(1 - g0) ** 2, g0 * (1 - g0)], [g0 * (1 - g0), g0 ** 2]])
        stiffness = np.array([np.diag([alpha * kk ** 2, 0.0]) + beta * kk ** 2 * coupling for kk in k])
        inverse = np.linalg.inv(inertia)
        lift = np.array([1.0, -(1 - g0) / g0])  # (u_st, w_st) = -T x / alpha * lift: no flow, p = 0

        def rhs(t, y):
            q = y[:2 * self.terms].reshape(self.terms, 2)
            v = y[2 * self.terms:].reshape(self.terms, 2)
            _, T1, T2 = self._load(t)
            lifting = (inertia @ lift * T2 + friction @ lift * T1) / alpha
            forces = np.outer(proj, lifting) - v @ friction.T - np.einsum("nij,nj->ni", stiffness, q)
            return np.concatenate([v.ravel(), (forces @ inverse.T).ravel()])

        return rhs

    def _integrate(self, rhs, size, times):
        sol = integrate.solve_ivp(rhs, (0.0, float(times[-1])), np.zeros(size), t_eval=times, method="DOP853",
                                  rtol=1e-10, atol=1e-14)
        if not sol.success:
            raise RuntimeError(f"telegraph reference: the modal ODEs failed: {sol.message}")
        return sol.y

    def solve(self, times):
        """The solid and fluid modal amplitudes at ``times``, each (len(times), terms)."""
        times = np.asarray(times, dtype=float)
        if self.model.kind == "doubly_incompressible":
            a = self._integrate(self._telegraph_rhs(), 2 * self.terms, times)[:self.terms].T
            return a, -(1 - self.model.g0) / self.model.g0 * a
        y = self._integrate(self._biot_rhs(), 4 * self.terms, times)
        q = y[:2 * self.terms].T.reshape(len(times), self.terms, 2)
        return q[:, :, 0], q[:, :, 1]

    def solid_displacement(self, x, times, amplitudes=None):
        """u(x, t), (len(times), len(x)); the solid label displacement is xi = -u at small strain.
        ``amplitudes``: :meth:`solve` at ``times``, if already computed."""
        a, _ = self.solve(times) if amplitudes is None else amplitudes
        k, _ = self._modes()
        T = np.array([self._load(t)[0] for t in times])
        return -np.outer(T, x) / self.model.alpha + a @ np.sin(np.outer(k, x))

    def bottom_strain(self, times, amplitudes=None):
        """The solid's strain u_x at the fixed bottom x = 0 (alpha u_x is the effective stress
        there: the wave's arrival and its reflection, which doubles it). ``amplitudes``: as in
        :meth:`solid_displacement`."""
        a, _ = self.solve(times) if amplitudes is None else amplitudes
        k, _ = self._modes()
        T = np.array([self._load(t)[0] for t in times])
        return -T / self.model.alpha + a @ k

    @property
    def wave_speed(self) -> float:
        """sqrt(g0 alpha / m) (doubly incompressible)."""
        m = self.model
        return math.sqrt(m.g0 * m.alpha / (m.g0 * m.rho_s0 + (1 - m.g0) ** 2 * m.rho_f))


# -- steady flow through a layer ------------------------------------------------------------
def friction_coefficient(model, g):
    """K(g) of ``[model] friction`` (constant, or Kozeny-Carman K (1-g)^2 g0 / ((1-g0)^2 g))."""
    if model.friction == "constant":
        return model.K + 0 * g
    return model.K * (1 - g) ** 2 * model.g0 / ((1 - model.g0) ** 2 * g)


@dataclasses.dataclass
class SteadyFlow:
    """Steady 1D flow through the layer [0, L]: pore pressure P at the drained upstream face
    x = 0 (effective traction free), 0 at the permeable support x = L (solid anchored).

    The fluid flux q = g u_f is uniform and Darcy's law g grad p = -K(g) u_f gives
    dx = -g^2 / (q K(g)) dp. Doubly incompressible: sigma_e = mu - P with the 1D
    sigma_e = alpha/2 (1 - s^2), s = X_x, and 1 - g = (1-g0) s. Compressible matrix: the total
    stress sigma_e(s, g) = -P is uniform and p = beta (g + (1-g0) s - 1) (`_sp_pressure_0`), which
    fix s and g at each p. Then q = (1/L) int_0^P g^2 / K(g) dp, x(p) by the same integral from p
    to P, and X(x) = L - int_x^L s.
    """

    model: object
    L: float
    drop: float

    def state(self, p):
        """(s = X_x, g) at pore pressure p."""
        m = self.model
        if m.kind == "doubly_incompressible":
            s = math.sqrt(1 + 2 * (self.drop - p) / m.alpha)
            return s, 1 - (1 - m.g0) * s

        def stress(s):
            g = p / m.beta + 1 - (1 - m.g0) * s
            Q = g + (1 - m.g0) * s - 1
            V = 0.5 * m.alpha * (s - 1) ** 2 + 0.5 * m.beta * Q ** 2
            return -m.alpha * (s - 1) * s - m.beta * Q * (1 - m.g0) * s + V - g * p + self.drop

        s = optimize.brentq(stress, 0.2, 5.0, xtol=1e-15)
        return s, p / m.beta + 1 - (1 - m.g0) * s

    def _integrand(self, p):
        _, g = self.state(p)
        return g ** 2 / float(friction_coefficient(self.model, g))

    @functools.cached_property
    def flux(self) -> float:
        return integrate.quad(self._integrand, 0.0, self.drop, epsabs=0, epsrel=1e-12)[0] / self.L

    def profile(self, points: int = 401):
        """(x, p, s, g) along the layer, upstream to downstream."""
        q = self.flux
        ps = np.linspace(self.drop, 0.0, points)
        x = np.array([integrate.quad(self._integrand, p, self.drop, epsabs=0, epsrel=1e-12)[0] / q for p in ps])
        states = np.array([self.state(p) for p in ps])
        return x, ps, states[:, 0], states[:, 1]

    def upstream_label(self, profile=None) -> float:
        """X(0) = L - int_0^L s dx: the solid label at the upstream face (xi(0) = X(0));
        ``profile``: a result of :meth:`profile`, if already computed."""
        x, _, s, _ = self.profile() if profile is None else profile
        return self.L - float(integrate.trapezoid(s, x))
