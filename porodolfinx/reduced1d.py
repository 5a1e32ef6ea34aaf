"""Method-of-lines solver of the paper's reduced 1D equations for the back-to-labels maps.

Unknowns on the periodic interval [-L, L): X(t,x) = x + xi, Y(t,x) = x + phi
(`xi_phi_def`), with xi, phi periodic.  Writing the convective terms as exact
derivatives, 2 X_t X_tx / X_x - X_t^2 X_xx / X_x^2 = d/dx (X_t^2 / X_x), the
equations read

compressible matrix (`PDE_XY`, potential `_sp_potential_0`, stress `_sp_sigma_e_2`):

    rho_f g0 (-Y_tt + d_x(Y_t^2/Y_x)) = -g0 Y_x d_x p + K (Y_t/Y_x - X_t/X_x)
    rho_s0   (-X_tt + d_x(X_t^2/X_x)) =  g0 Y_x d_x p + d_x(sigma_e + s) + K (X_t/X_x - Y_t/Y_x)

doubly incompressible (`PDE_XY_2_incompressible`): the fluid equation gains
-g0 Y_x d_x mu, the solid one -(1 - g0 Y_x) d_x mu, and
(1-g0) X_t + g0 Y_t = C(t) (`incompr_cond_simplified`); mu_x follows from
`incompressibility_mu` with C'(t) from `mu_periodic`.

With Q = g0 Y_x + (1-g0) X_x:
    sigma_e = -alpha/2 (X_x^2 - 1) - beta/2 (Q^2 - 1)                (`_sp_sigma_e_2`)
    p       = beta (Q - 1) = dV/dg at fixed b                         (`_sp_pressure_0`)
The printed `_sp_pressure_1` carries a spurious factor g0 (erratum, docs/formulation.md, section 2) and
is not used.  In the doubly incompressible model Q = 1 identically, so the beta
terms vanish and V reduces to `pot_incompressible`.

Spatial derivatives: second-order central differences (`derivs_XY`) or FFT.  In
both, the discrete derivative of a periodic grid function sums to zero, so the
conservation form makes the discrete total momentum exact (`cons_momentum`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import integrate

from .config import Config
from .initial import initial_labels
from .muscle import muscle_stress_1d
from .output1d import Solution1D
from .progress import ProgressLine


class PeriodicDerivative:
    """d/dx on a uniform periodic grid of N points with spacing h."""

    def __init__(self, n: int, h: float, kind: str):
        self.kind = kind
        self.h = h
        if kind == "spectral":
            k = 2.0 * np.pi * np.fft.rfftfreq(n, d=h)
            if n % 2 == 0:
                k[-1] = 0.0  # the Nyquist mode has no real derivative
            self._ik = 1j * k
            self._n = n

    def __call__(self, f: np.ndarray) -> np.ndarray:
        """Derivative along axis 0 (further axes are a batch of grid functions)."""
        if self.kind == "spectral":
            ik = self._ik.reshape((-1,) + (1,) * (f.ndim - 1))
            return np.fft.irfft(ik * np.fft.rfft(f, axis=0), n=self._n, axis=0)
        return (np.roll(f, -1, axis=0) - np.roll(f, 1, axis=0)) / (2.0 * self.h)


def output_times(t_end: float, interval: float) -> np.ndarray:
    """0, interval, 2 interval, ... up to t_end; t_end itself is always the last entry."""
    count = int(math.floor(t_end / interval + 1e-9))
    times = np.minimum(interval * np.arange(count + 1), t_end)
    if t_end - times[-1] > 1e-9 * t_end:
        times = np.append(times, t_end)
    times[-1] = t_end
    return times


@dataclasses.dataclass
class ReducedSolution(Solution1D):
    """Output of a reduced run, with the label rates xi_t, phi_t."""

    xi_t: np.ndarray = None
    phi_t: np.ndarray = None

    @property
    def extra_profiles(self) -> dict[str, np.ndarray]:
        return dict(xi_t=self.xi_t, phi_t=self.phi_t)


class ReducedSolver:
    """The reduced 1D system as a first-order ODE system y' = f(t, y).

    State y = [xi, phi, xi_t, phi_t, W_diss, W_musc] where W_diss = int_0^t int K (u_f-u_s)^2
    and W_musc = int_0^t int u_s d_x s are carried along so that the energy balance
    E(t) - E(0) + W_diss - W_musc = 0 (`diss_energy`) can be checked to solver tolerance.
    """

    def __init__(self, cfg: Config):
        self.cfg = cfg
        m = cfg.model
        self.doubly = m.kind == "doubly_incompressible"
        n, L = cfg.domain.cells, cfg.domain.L
        self.n = n
        self.h = 2.0 * L / n
        self.x = -L + self.h * np.arange(n)
        self.d = PeriodicDerivative(n, self.h, cfg.reduced.derivative)
        self.muscle = muscle_stress_1d(cfg.muscle, L)
        self.g0, self.rho_f, self.rho_s0 = m.g0, m.rho_f, m.rho_s0
        self.K, self.alpha, self.beta = m.K, m.alpha, m.beta

    # -- state ------------------------------------------------------------------------
    def split(self, y: np.ndarray):
        n = self.n
        return y[:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n]

    def initial_state(self) -> np.ndarray:
        xi, phi = initial_labels(self.cfg, self.x)
        return np.concatenate([xi, phi, np.zeros(2 * self.n), [0.0, 0.0]])

    # -- constitutive relations --------------------------------------------------------
    def _fields(self, t: float, y: np.ndarray) -> dict[str, np.ndarray]:
        xi, phi, xt, yt = self.split(y)
        g0, d = self.g0, self.d
        Xx, Yx = 1.0 + d(xi), 1.0 + d(phi)
        Q = g0 * Yx + (1.0 - g0) * Xx
        sigma = -0.5 * self.alpha * (Xx ** 2 - 1.0) - 0.5 * self.beta * (Q ** 2 - 1.0)
        p = self.beta * (Q - 1.0)
        s = self.muscle(t, self.x.reshape((-1,) + (1,) * (xi.ndim - 1)) + xi)
        u_s, u_f = -xt / Xx, -yt / Yx
        return dict(xi=xi, phi=phi, Xt=xt, Yt=yt, Xx=Xx, Yx=Yx, sigma=sigma, p=p, s=s, u_s=u_s, u_f=u_f)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        f = self._fields(t, y)
        g0, d, K = self.g0, self.d, self.K
        Xt, Yt, Xx, Yx = f["Xt"], f["Yt"], f["Xx"], f["Yx"]
        px = d(f["p"])
        ds = d(f["s"])
        friction = K * (f["u_s"] - f["u_f"])  # K (Y_t/Y_x - X_t/X_x)
        # accelerations without the multiplier (R_Y, R_X of `eq_XY_short`)
        Ytt = d(Yt ** 2 / Yx) + (g0 * Yx * px - friction) / (self.rho_f * g0)
        Xtt = d(Xt ** 2 / Xx) - (g0 * Yx * px + d(f["sigma"]) + ds - friction) / self.rho_s0
        if self.doubly:
            solid_fraction = 1.0 - g0 * Yx
            denom = g0 * Yx / self.rho_f + (1.0 - g0) * solid_fraction / self.rho_s0
            A = (g0 * Ytt + (1.0 - g0) * Xtt) / denom
            B = 1.0 / denom
            dC = A.sum(axis=0) / B.sum(axis=0)  # `mu_periodic`: mean of mu_x is zero
            mu_x = -A + dC * B  # `incompressibility_mu`
            Ytt = Ytt + Yx * mu_x / self.rho_f
            Xtt = Xtt + solid_fraction * mu_x / self.rho_s0
        dissipation = self.h * np.sum(K * (f["u_f"] - f["u_s"]) ** 2, axis=0)
        muscle_power = self.h * np.sum(f["u_s"] * ds, axis=0)
        return np.concatenate([Xt, Yt, Xtt, Ytt, dissipation[None], muscle_power[None]])

    def jacobian(self, t: float, y: np.ndarray, batch: int = 256) -> np.ndarray:
        """Forward-difference Jacobian of :meth:`rhs`, evaluated on batches of states."""
        f0 = self.rhs(t, y)
        size = y.size
        jac = np.empty((size, size))
        steps = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(y))
        for start in range(0, size, batch):
            cols = np.arange(start, min(start + batch, size))
            ys = np.repeat(y[:, None], cols.size, axis=1)
            ys[cols, np.arange(cols.size)] += steps[cols]
            jac[:, cols] = (self.rhs(t, ys) - f0[:, None]) / steps[cols]
        return jac

    def diagnostics(self, t: float, y: np.ndarray) -> dict[str, float]:
        """Momenta (`fluid_solid_momentum`), energy (`diss_energy`) and D(t) (`Lagr_var_connect`)."""
        f = self._fields(t, y)
        g0, h = self.g0, self.h
        Xt, Yt, Xx, Yx = f["Xt"], f["Yt"], f["Xx"], f["Yx"]
        M_s = -self.rho_s0 * h * Xt.sum()
        M_f = -self.rho_f * g0 * h * Yt.sum()
        kinetic = 0.5 * self.rho_f * g0 * Yt ** 2 / Yx + 0.5 * self.rho_s0 * Xt ** 2 / Xx
        Q = g0 * Yx + (1.0 - g0) * Xx
        potential = 0.5 * self.alpha * (Xx - 1.0) ** 2 + 0.5 * self.beta * (Q - 1.0) ** 2
        ds = self.d(f["s"])
        out = dict(
            t=t, M_s=M_s, M_f=M_f, M=M_s + M_f,
            E=h * np.sum(kinetic + potential),
            dissipation=h * np.sum(self.K * (f["u_f"] - f["u_s"]) ** 2),
            muscle_power=h * np.sum(f["u_s"] * ds),
            work_dissipated=y[-2], work_muscle=y[-1],
            min_stretch=float(min(Xx.min(), Yx.min())),
        )
        if self.doubly:
            D = (1.0 - g0) * f["xi"] + g0 * f["phi"]
            out.update(D_mean=float(D.mean()), D_spread=float(D.max() - D.min()))
        return out

    # -- time integration -------------------------------------------------------------
    def solve(self, progress: bool = True) -> ReducedSolution:
        cfg = self.cfg
        times = output_times(cfg.time.t_end, cfg.output.interval)
        method = getattr(integrate, cfg.reduced.integrator)
        y0 = self.initial_state()
        implicit = cfg.reduced.integrator in ("LSODA", "BDF", "Radau")
        options = dict(jac=self.jacobian) if implicit else {}
        solver = method(self.rhs, 0.0, y0, cfg.time.t_end, rtol=cfg.reduced.rtol, atol=cfg.reduced.atol, **options)
        states = [y0]
        next_out = 1
        steps = 0
        message = "completed"
        completed = True
        line = ProgressLine(f"reduced1d {cfg.model.kind}", cfg.time.t_end, enabled=progress)
        while next_out < len(times):
            solver.step()
            steps += 1
            if solver.status == "failed":
                completed, message = False, f"integrator {cfg.reduced.integrator} failed at t = {solver.t:.6g}: {solver.message}"
                break
            stretch, where = self._min_stretch(solver.y)
            if not np.isfinite(solver.y).all() or stretch < cfg.reduced.min_stretch:
                completed = False
                message = (f"solution lost regularity at t = {solver.t:.6g} (step {steps}): "
                           f"min(X_x, Y_x) = {stretch:.3g} < min_stretch = {cfg.reduced.min_stretch} "
                           f"at x = {where:.4g}; outputs up to t = {times[next_out - 1]:.6g} kept")
                break
            if solver.t >= times[next_out] or solver.status == "finished":
                dense = solver.dense_output()
                while next_out < len(times) and times[next_out] <= solver.t:
                    states.append(dense(times[next_out]))
                    next_out += 1
            if solver.status == "finished":
                break
            line.update(solver.t, f"steps {steps}")
        line.update(times[next_out - 1], f"steps {steps}, {message}", force=True)
        return self._collect(times[:len(states)], np.array(states), completed, message, steps)

    def _min_stretch(self, y: np.ndarray) -> tuple[float, float]:
        xi, phi, _, _ = self.split(y)
        stretch = np.minimum(1.0 + self.d(xi), 1.0 + self.d(phi))
        i = int(np.argmin(stretch))
        return float(stretch[i]), float(self.x[i])

    def _collect(self, t, states, completed, message, steps) -> ReducedSolution:
        rows = [self.diagnostics(ti, yi) for ti, yi in zip(t, states)]
        series = {key: np.array([r[key] for r in rows]) for key in rows[0]}
        series["energy_residual"] = series["E"] - series["E"][0] + series["work_dissipated"] - series["work_muscle"]
        n = self.n
        return ReducedSolution(
            x=self.x.copy(), t=np.asarray(t), xi=states[:, :n], phi=states[:, n:2 * n],
            xi_t=states[:, 2 * n:3 * n], phi_t=states[:, 3 * n:4 * n],
            timeseries=series, completed=completed, message=message, steps=steps)


def solve_reduced(cfg: Config, progress: bool = True) -> ReducedSolution:
    """Run the reduced 1D solver for ``cfg`` and return its outputs."""
    return ReducedSolver(cfg).solve(progress=progress)
