"""Active forces and time-dependent friction in the energy balance (the sneeze's pump and valves).

Forces the variational principle does not produce enter the Lagrange-d'Alembert principle as
external forces (:class:`porodolfinx.forms.PorousModel` ``forces``), and the energy balance gains
their power: dE/dt = -D + P, with D the friction's (and the water viscosity's) dissipation and P
the power of the muscles and the forces. A valve, a friction factor that changes with time, does
no work: it only changes D. Here, on the periodic square (no boundary fluxes), a pump of the
sneeze's kind (K v on the water, -K v on the matrix, K the friction law's coefficient) drives the
water through the matrix from rest while a valve raises the friction of half the square; BDF2's
energy-balance residual E(t) - E(0) + int D - int P must vanish at second order in dt, and the
pump, a pair of internal forces, must leave the total momentum at zero. Serial and under
``mpirun -n 2``.
"""

import numpy as np
import ufl
from dolfinx import fem
from helpers import observed_orders
from mpi4py import MPI

from porodolfinx.config import Config
from porodolfinx.driver import Driver
from porodolfinx.hoop import HoopStiffness
from porodolfinx.interval import PeriodicBox, interior_pin_point, periodic_box_map, periodic_box_mesh
from porodolfinx.materials import BlendedMaterial, UniformMaterial
from porodolfinx.muscle import LabelMuscle
from porodolfinx.pump import SlipPump
from porodolfinx.sneeze_protocol import smooth_ramp
from porodolfinx.timestepping import TimeStepper

COMM = MPI.COMM_WORLD
T_END = 1.0


class SwirlPump(SlipPump):
    """The sneeze's kind of pump (K(g) v on the water, -K(g) v on the matrix) with the slip velocity
    v(X) = V s(t) (sin(2 pi X_1 / W), sin(pi X_0 / L)), periodic on the box. It starts smoothly (s
    from 0 to 1 over the run's first quarter), so the solution is smooth in time."""

    def __init__(self, msh, cfg: Config, speed: float):
        self.length, self.width, self.speed = cfg.domain.L, cfg.domain.width, speed
        self.state = fem.Constant(msh, 0.0)
        self.course = smooth_ramp([0.0, 1.0], [0.25 * T_END])

    def update(self, t: float) -> None:
        self.state.value = self.course(t)

    def slip_velocity(self, X):
        pattern = ufl.as_vector((ufl.sin(2 * ufl.pi * X[1] / self.width), ufl.sin(ufl.pi * X[0] / self.length)))
        return self.speed * self.state * pattern


class ClosingValve:
    """A friction factor 1 + (closure - 1) s(t) c(X): the left half of the box (c = (1 - sin(pi X_0 / 2L))^2 / 4
    is a smooth bump there) closes, s going from 0 to 1 over the run's second quarter."""

    def __init__(self, msh, cfg: Config, closure: float):
        self.length, self.closure = cfg.domain.L, closure
        self.state = fem.Constant(msh, 0.0)
        self.course = smooth_ramp([0.0, 0.0, 1.0], [0.25 * T_END, 0.25 * T_END])

    def update(self, t: float) -> None:
        self.state.value = self.course(t)

    def __call__(self, X):
        bump = 0.25 * (1 - ufl.sin(ufl.pi * X[0] / (2 * self.length))) ** 2
        return 1 + (self.closure - 1) * self.state * bump


class PumpedBox(PeriodicBox):
    """The periodic box, its matrix pumped through and half of it closing; ``hoops`` (optional)
    holds the matrix with a hoop stiffness about the axis x_0 = 0."""

    def __init__(self, cfg: Config, speed: float, closure: float, hoops: HoopStiffness | None = None):
        super().__init__(cfg)
        self.speed, self.closure, self.hoops = speed, closure, hoops

    def build(self, comm):
        cfg = self.cfg
        msh = periodic_box_mesh(cfg, comm)
        valve, pump = ClosingValve(msh, cfg, self.closure), SwirlPump(msh, cfg, self.speed)
        uniform = UniformMaterial(g0=cfg.model.g0, rho_s0=cfg.model.rho_s0)
        material = BlendedMaterial(indicator=lambda X: 1.0, body=uniform, bath=uniform, friction_field=valve)
        forces = [pump] + ([self.hoops] if self.hoops is not None else [])
        self.stepper = TimeStepper(cfg, msh, [periodic_box_map(cfg)], pin_point=interior_pin_point(cfg),
                                   material=material, forces=forces, clocks=[valve, pump],
                                   muscle=LabelMuscle(cfg.muscle, cfg.domain, msh))
        return self.stepper


def pumped_run(dt: float, viscosity: float = 0.0, hoops: HoopStiffness | None = None):
    cfg = Config().replace(model=dict(kind="doubly_incompressible", K=2.0, viscosity=viscosity),
                           muscle=dict(kind="none"),
                           domain=dict(L=1.0, cells=6, dim=2, cell="simplex", width=2.0, cross_cells=6),
                           time=dict(t_end=T_END, dt=dt, scheme="bdf2"), output=dict(interval=0.2),
                           solver=dict(atol=1e-12, rtol=1e-12))
    result = Driver(PumpedBox(cfg, speed=0.2, closure=10.0, hoops=hoops), COMM, progress=False).run()
    assert result.completed, result.message
    return result.series


def test_pump_and_valve_close_the_energy_balance_at_second_order():
    """BDF2, with the water's viscosity (its term in D). Measured (6 x 6 cells, up to t = 1): the
    residual over the pump's work 1.9e-2, 5.5e-3, 1.5e-3 at dt = 0.1, 0.05, 0.025, orders 1.75,
    1.92 (the valve's C1 ramp slows the first); the pump's work is 9 times the final energy (most
    of it dissipated) and the total momentum stays at 2e-16 of the gross. Bugs it catches: the
    pump's power left out of the balance (no work at all), the valve's factor left out of the
    dissipation (residual 0.30 of the work at dt = 0.025), the reaction on the matrix dropped or
    with the water's sign (the momentum reaches 8e-5, 3e-4 of the gross)."""
    dts = [0.1, 0.05, 0.025]
    runs = [pumped_run(dt, viscosity=0.05) for dt in dts]
    residuals = [np.abs(s["energy_residual"]).max() / s["work_muscle"][-1] for s in runs]
    orders = observed_orders(dts, residuals)
    finest = runs[-1]
    assert finest["work_muscle"][-1] > 5 * finest["E"][-1] > 0
    assert orders.min() > 1.65 and orders[-1] > 1.85, (residuals, orders)
    assert residuals[-1] < 2e-3, residuals
    for key in ("M", "M_1"):
        assert np.abs(finest[key]).max() <= 1e-10 * finest["M_gross"].max(), key


def test_hoop_stiffness_stores_the_work_done_against_it():
    """The 2D section's hoop stiffness (:class:`porodolfinx.hoop.HoopStiffness`) is a potential
    force: its energy 1/2 E ((x_0 - X_0) / R)^2 is in E, and the force is minus its derivative, so
    the energy balance of the pumped box closes at BDF2's second order with the hoops holding the
    matrix. Measured (6 x 6 cells, E = 5, up to t = 1): the hoop energy is 3 % of E at the end;
    the residual over the pump's work 2.0e-2, 6.3e-3, 1.7e-3 at dt = 0.1, 0.05, 0.025 (orders
    1.68, 1.91). Bugs it catches: the hoop energy left out of E (its power then counted nowhere:
    residuals 2.6e-2, 1.4e-2, 1.0e-2, orders 0.90, 0.46), the force twice the energy's derivative
    (5.5e-3 at dt = 0.025, orders 1.23, 0.84), the force pushing away from the rest position
    (Newton diverges at t = 0.9)."""
    hoops = HoopStiffness(modulus=5.0, radius_floor=0.25)
    dts = [0.1, 0.05, 0.025]
    runs = [pumped_run(dt, hoops=hoops) for dt in dts]
    residuals = [np.abs(s["energy_residual"]).max() / s["work_muscle"][-1] for s in runs]
    orders = observed_orders(dts, residuals)
    assert orders.min() > 1.65 and orders[-1] > 1.85, (residuals, orders)
    assert residuals[-1] < 2e-3, residuals
