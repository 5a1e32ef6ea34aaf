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
  c_v = g0^2 M_oed / K (docs/formulation.md, section 3), B = 1.
* :class:`Mandel`: a rectangle squeezed between rigid frictionless plates, drained at its free
  sides (Mandel 1953; the form of Cheng & Detournay 1988, Int. J. Numer. Anal. Meth. Geomech.
  12:551, and Abousleiman et al. 1996, Geotechnique 46:187), plane strain.
* :class:`Telegraph`: the column's linear dynamic response with inertia (docs/formulation.md, section 3:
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


# -- Cryer ------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Cryer:
    """A sphere of radius ``a``, drained at its surface, under the compressive surface traction
    ``load`` (total stress sigma_rr(a) = -load) applied suddenly at t = 0+ (Cryer 1963, Q J Mech
    Appl Math 16:401; the form with compressible constituents as in Verruijt, Theory and Problems
    of Poroelasticity, 2016, the chapter on Cryer's problem). Derived here from the spherically
    symmetric equations, so that it depends on no other code:

    * equilibrium with a radial displacement u(r, t) gives (lambda + 2G) eps - p = f(t), eps the
      volumetric strain: the 1D-strain modulus M_oed = lambda + 2G; the surface traction gives
      f = (-load M_oed + 4G/3 P) / K_d, P(t) the volume average of p and K_d = lambda + 2G/3;
    * storage: (1/M + 1/M_oed) p_t = k lap p - f'(t) / M_oed, so p_t = c lap p - beta P'(t) with
      the consolidation coefficient c = k / (1/M + 1/M_oed) (the 1D one,
      :attr:`BiotParameters.consolidation_1d`) and beta = 4G / (3 K_d M_oed (1/M + 1/M_oed));
    * undrained at t = 0+: p0 = B load, B = M / (K_d + M) (Skempton's coefficient; 1 for
      incompressible constituents);
    * by Laplace transform, p(r, t) = p0 sum_j (1 + beta) (1 - a sin(xi_j r/a) / (r sin xi_j))
      exp(-xi_j^2 c t / a^2) / D_j with D_j = -(3 beta / 2) (1/sin^2 xi_j + cot xi_j / xi_j
      - 2/xi_j^2), over the positive roots of (1 + beta) xi^2 + 3 beta (xi cot xi - 1) = 0 (for
      incompressible constituents 1 - xi cot xi = eta xi^2 / 2 with eta = (1 - nu) / (1 - 2 nu),
      Cryer's equation), one in each interval (n pi, (n + 1) pi);
    * the surface displacement (outward positive) is u(a, t) = -a (load - P(t)) / (3 K_d): from
      -a (1 - B) load / (3 K_d) undrained to -a load / (3 K_d) drained.

    :meth:`centre_pressure_laplace` gives the transformed solution this series inverts
    (checked against the series by a numerical inversion, and both against
    :func:`cryer_radial_fe`, in tests/test_cryer.py).
    """

    biot: BiotParameters
    radius: float
    load: float
    terms: int = 300

    def __post_init__(self):
        if self.biot.dim != 3:
            raise ValueError("Cryer's sphere is three-dimensional: biot_parameters(model, 3)")

    @property
    def drained_bulk(self) -> float:
        return self.biot.bulk

    @property
    def consolidation(self) -> float:
        """c = k / (1/M + 1/M_oed)."""
        return self.biot.consolidation_1d

    @property
    def beta(self) -> float:
        b = self.biot
        return 4.0 * b.shear / (3.0 * b.bulk * b.oedometric * b.storage_oedometric)

    @property
    def initial_pressure(self) -> float:
        """p0 = B load."""
        return self.biot.skempton * self.load

    def time_factor(self, t):
        """c t / a^2."""
        return self.consolidation * np.asarray(t, dtype=float) / self.radius ** 2

    @functools.cached_property
    def roots(self) -> np.ndarray:
        beta = self.beta

        def g(x):  # the characteristic equation times sin(xi): smooth
            return ((1 + beta) * x ** 2 - 3 * beta) * np.sin(x) + 3 * beta * x * np.cos(x)

        # g ~ xi^3 > 0 near 0 (it cancels to round-off below 1e-4), g(n pi) = 3 beta n pi (-1)^n
        lower = [1e-2] + [n * np.pi + 1e-9 for n in range(1, self.terms)]
        return np.array([optimize.brentq(g, lo, (n + 1) * np.pi - 1e-9, xtol=1e-15, maxiter=200)
                         for n, lo in enumerate(lower)])

    @functools.cached_property
    def _weights(self) -> np.ndarray:
        xi, beta = self.roots, self.beta
        return -(1.5 * beta) * (1 / np.sin(xi) ** 2 + 1 / (np.tan(xi) * xi) - 2 / xi ** 2)

    @property
    def earliest_time_factor(self) -> float:
        """c t / a^2 below which :attr:`terms` terms do not converge (exp(-xi_max^2 c t / a^2) > e^-40)."""
        return 40.0 / (np.pi * self.terms) ** 2

    def _decay(self, t) -> np.ndarray:
        T = self.time_factor(t)
        if np.any(T < self.earliest_time_factor):
            raise ValueError(f"Cryer series: c t / a^2 = {float(np.min(T)):.3g} is below "
                             f"{self.earliest_time_factor:.3g}, where {self.terms} terms do not converge; "
                             "give more terms")
        return np.exp(-np.outer(T, self.roots ** 2))

    def pressure(self, r, t) -> np.ndarray:
        """p(r, t) for t > 0 (arrays of radii at one time)."""
        r = np.atleast_1d(np.asarray(r, dtype=float))
        xi = self.roots
        with np.errstate(invalid="ignore", divide="ignore"):
            shape = np.where(r[:, None] > 0, self.radius * np.sin(np.outer(r, xi) / self.radius)
                             / (r[:, None] * np.sin(xi)), xi / np.sin(xi))
        terms = (1 + self.beta) * (1 - shape) / self._weights * self._decay([t])[0]
        return self.initial_pressure * terms.sum(axis=1)

    def centre_pressure(self, t) -> np.ndarray:
        """p(0, t) for times t > 0."""
        xi = self.roots
        terms = (1 + self.beta) * (1 - xi / np.sin(xi)) / self._weights
        return self.initial_pressure * (self._decay(t) @ terms)

    def mean_pressure(self, t) -> np.ndarray:
        """P(t), the volume average of p, for times t > 0."""
        beta = self.beta
        return self.initial_pressure * (self._decay(t) @ (-(1 + beta) / beta / self._weights))

    def surface_displacement(self, t) -> np.ndarray:
        """u(a, t), outward positive, for times t > 0 (-a (load - P) / (3 K_d))."""
        return -self.radius * (self.load - self.mean_pressure(t)) / (3.0 * self.drained_bulk)

    def centre_pressure_laplace(self, s) -> np.ndarray:
        """The Laplace transform of p(0, t) at complex ``s``: p0 (1 + beta) (1 - x / sinh x) /
        (s (1 + beta Phi(x))), x = a sqrt(s / c), Phi = 1 - 3 (x coth x - 1) / x^2."""
        s = np.asarray(s, dtype=complex)
        x = self.radius * np.sqrt(s / self.consolidation)
        phi = 1 - 3 * (x / np.tanh(x) - 1) / x ** 2
        return self.initial_pressure * (1 + self.beta) * (1 - x / np.sinh(x)) / (s * (1 + self.beta * phi))

    def peak(self) -> tuple[float, float]:
        """(time, value) of the centre pressure's maximum (the Mandel-Cryer effect)."""
        a2c = self.radius ** 2 / self.consolidation
        times = a2c * np.logspace(np.log10(self.earliest_time_factor), 0.5, 2000)
        i = int(np.argmax(self.centre_pressure(times)))
        best = optimize.minimize_scalar(lambda s: -self.centre_pressure([s])[0], bracket=(times[max(i - 1, 0)],
                                        times[i], times[min(i + 1, len(times) - 1)]))
        return float(best.x), float(-best.fun)


def talbot_inversion(transform, t: float, nodes: int = 32) -> float:
    """f(t) from its Laplace transform by the fixed Talbot contour (Abate & Valko 2004, Int J Numer
    Meth Eng 60:979): accurate to about 1e-9 in double precision for smooth decaying f."""
    r = 2.0 * nodes / (5.0 * t)
    theta = np.arange(1, nodes) * np.pi / nodes
    cot = 1.0 / np.tan(theta)
    s = r * theta * (cot + 1j)
    sigma = theta + (theta * cot - 1.0) * cot
    total = 0.5 * np.exp(r * t) * transform(np.array([r + 0j]))[0].real
    total += np.sum((np.exp(t * s) * transform(s) * (1 + 1j * sigma)).real)
    return float(r / nodes * total)


def cryer_radial_fe(biot: BiotParameters, radius: float, load: float, times, elements: int = 200,
                    steps_per_unit: int = 4000) -> dict[str, np.ndarray]:
    """Cryer's problem solved by a radial finite-element method, independent of the series: the
    spherically symmetric linear poroelastic equations in r in [0, a] (weight r^2), P2 radial
    displacement u (u(0) = 0), P1 pore pressure p (p(a) = 0), sigma_rr(a) = -load from t = 0+;
    implicit Euler from the undrained state, Richardson-extrapolated over dt and dt/2 (second
    order), ``steps_per_unit`` steps per a^2 / c. Returns the centre pressure and the surface
    displacement (outward positive) at ``times``."""
    from scipy.linalg import lu_factor, lu_solve

    b = biot
    lam, G, S, k = b.lame, b.shear, 1.0 / b.biot_modulus, b.mobility
    n = elements
    nodes = np.linspace(0.0, radius, n + 1)
    nu, npr = 2 * n + 1, n + 1
    gauss, gw = np.polynomial.legendre.leggauss(4)
    Kuu = np.zeros((nu, nu))
    Kup = np.zeros((nu, npr))
    Mpp = np.zeros((npr, npr))
    Kpp = np.zeros((npr, npr))
    for e in range(n):
        r0, r1 = nodes[e], nodes[e + 1]
        h = r1 - r0
        for xg, wg in zip(gauss, gw):
            s = 0.5 * (xg + 1)
            r = r0 + s * h
            w = wg * 0.5 * h * r ** 2
            N2 = np.array([2 * (s - 0.5) * (s - 1), -4 * s * (s - 1), 2 * s * (s - 0.5)])
            dN2 = np.array([4 * s - 3, -8 * s + 4, 4 * s - 1]) / h
            N1, dN1 = np.array([1 - s, s]), np.array([-1.0, 1.0]) / h
            iu, ip = [2 * e, 2 * e + 1, 2 * e + 2], [e, e + 1]
            err, ett = dN2, N2 / r  # eps_rr, eps_theta of each shape
            vol = err + 2 * ett
            shear = np.outer(err, err) + 2 * np.outer(ett, ett)
            Kuu[np.ix_(iu, iu)] += w * (lam * np.outer(vol, vol) + 2 * G * shear)
            Kup[np.ix_(iu, ip)] += w * np.outer(vol, N1)
            Mpp[np.ix_(ip, ip)] += w * S * np.outer(N1, N1)
            Kpp[np.ix_(ip, ip)] += w * k * np.outer(dN1, dN1)
    force = np.zeros(nu)
    force[-1] = -load * radius ** 2
    free_u, free_p = np.arange(1, nu), np.arange(npr - 1)  # u(0) = 0, p(a) = 0
    Kuu, Kup = Kuu[np.ix_(free_u, free_u)], Kup[np.ix_(free_u, free_p)]
    Mpp, Kpp, force = Mpp[np.ix_(free_p, free_p)], Kpp[np.ix_(free_p, free_p)], force[free_u]
    nfu = len(free_u)

    def run(dt):
        # [Kuu, -Kup; Kup^T, Mpp + dt Kpp] [u; p]^{n+1} = [f; Kup^T u^n + Mpp p^n]  (implicit Euler)
        A = np.block([[Kuu, -Kup], [Kup.T, Mpp + dt * Kpp]])
        lu = lu_factor(A)
        u, p = np.zeros(nfu), np.zeros(len(free_p))
        # the undrained jump at t = 0+: no time for flow
        y = lu_solve(lu_factor(np.block([[Kuu, -Kup], [Kup.T, Mpp]])), np.concatenate([force, np.zeros(len(free_p))]))
        u, p = y[:nfu], y[nfu:]
        out_p, out_u, t, i = [], [], 0.0, 0
        for target in np.sort(np.asarray(times, dtype=float)):
            while t < target - 1e-12 * max(target, 1.0):
                y = lu_solve(lu, np.concatenate([force, Kup.T @ u + Mpp @ p]))
                u, p = y[:nfu], y[nfu:]
                t += dt
                i += 1
            out_p.append(p[0])
            out_u.append(u[-1])
        return np.array(out_p), np.array(out_u)

    dt = radius ** 2 / b.consolidation_1d / steps_per_unit
    grid = np.asarray(times, dtype=float) / dt
    if np.abs(grid - np.round(grid)).max() > 1e-6:
        raise ValueError("cryer_radial_fe: the times must be multiples of a^2 / (c steps_per_unit)")
    coarse, fine = run(dt), run(dt / 2)
    return {"centre_pressure": 2 * fine[0] - coarse[0], "surface_displacement": 2 * fine[1] - coarse[1]}
