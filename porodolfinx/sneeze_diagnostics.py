"""The sneeze's derived quantities: volumes, fluxes and the seepage out of the body.

Volume bookkeeping (DESIGN.md section 5). With both constituents incompressible and the
solid kept in the box, the mixture flux through the open top integrates to zero: a sponge
does not raise the water level, the water it expels fills the room its body gave up. The
checks are therefore: the solid volume int (1-g) is conserved; the sponge volume
V = int chi(X) dx (chi the body indicator of the label) decreases by the water that leaves
the body, whose rate is the seepage -int g (u_f - u_s) . grad chi_h dx through the moving
body surface (chi_h: chi(X) in the multiplier's space); the consistent flux through the open
top stays zero; and the water through the osculum section is recorded as the expelled volume.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import ufl
from dolfinx import fem

from .diagnostics import Column, StateValue, StepIntegral, integral
from .forms import Fields, measure

# the label map is a bijection of the box (walls to walls), so int f(X) det grad X is exactly
# int f; only the quadrature of the sharp material fields limits it. 3D: 20 would mean 1771
# points per cell and a long JIT
VOLUME_QUADRATURE_DEGREE = {2: 20, 3: 10}
MM = 1e-3  # the length unit, m


class SneezeDiagnostics:
    """The compiled forms of the sneeze's diagnostics for ``stepper``, on the mesh ``sponge``
    (:class:`geometry.sponge.SpongeMesh`), with the body indicator ``tissue(X)`` and the
    multiplier's degree ``multiplier_degree``."""

    def __init__(self, stepper, sponge, tissue, multiplier_degree: int):
        self.stepper = stepper
        model, msh = stepper.model, sponge.mesh
        dx = model.dx
        dx_volume = ufl.dx(domain=msh, metadata={"quadrature_degree": VOLUME_QUADRATURE_DEGREE[msh.geometry.dim]})
        markers = sponge.markers
        dS = measure("dS", msh, model.cfg, sponge.facet_tags)
        ds = measure("ds", msh, model.cfg, sponge.facet_tags)
        up = ufl.unit_vector(msh.geometry.dim - 1, msh.geometry.dim)
        n = ufl.FacetNormal(msh)

        state = Fields.of(stepper.w)
        g = model.porosity(state)
        chi = tissue(model.label(state))
        self.volumes = {
            "sponge_volume": fem.form(chi * dx_volume),
            "solid_volume": fem.form((1 - g) * dx_volume),
            "sponge_solid": fem.form(chi * (1 - g) * dx_volume),
        }
        # fluxes through the osculum section and the top's surface, at the scheme's state of the step
        # (the midpoint, or its end)
        mid = stepper.step_state()
        self.rule, self.end_rule = stepper.scheme.rate_rule, stepper.scheme.end_rate_rule
        g_mid = model.porosity(mid)
        self.osculum_flux = fem.form(ufl.avg(g_mid * ufl.dot(mid.u_f, up)) * dS(markers.osculum))
        self.outflow_flux = fem.form(g_mid * ufl.dot(mid.u_f, n) * ds(markers.bath_top))
        # seepage out of the body, -int g (u_f - u_s) . grad chi_h with chi_h the body indicator
        # interpolated into the multiplier's space: the discrete constraint then holds for it exactly
        # (int flux . grad chi_h = 0), and its rate is the body's volume rate up to chi - chi_h
        Q = fem.FunctionSpace(msh, ("Lagrange", multiplier_degree))
        self.body_h = fem.Function(Q)
        self.body_expression = fem.Expression(chi, Q.element.interpolation_points())
        self.seepage = fem.form(-g * ufl.dot(state.u_f - state.u_s, ufl.grad(self.body_h)) * dx)
        # the consistent (variational) flux through the open top: int F . grad q_top, q_top = 1 on
        # the top's nodes and 0 elsewhere, F = g u_f + (1-g) u_s (the surface integral converges at
        # first order only, the constraint being imposed weakly)
        top = fem.Function(Q)
        fdim = msh.topology.dim - 1
        top_dofs = fem.locate_dofs_topological(Q, fdim, sponge.facet_tags.find(markers.bath_top))
        top.x.array[top_dofs] = 1.0
        top.x.scatter_forward()
        self.consistent_outflow = fem.form(ufl.dot(g * state.u_f + (1 - g) * state.u_s, ufl.grad(top)) * dx)

    def seepage_rate(self, stepper) -> float:
        """Water leaving the body per unit time at the current state (nondimensional)."""
        self.body_h.interpolate(self.body_expression)
        return stepper.integral(self.seepage)

    def state_values(self) -> list[StateValue]:
        return [StateValue(name, integral(form)) for name, form in self.volumes.items()]

    def step_integrals(self) -> list[StepIntegral]:
        """In the order of the time series; the end-state rule (trapezoid, or BDF2's own) where the
        constraint holds (step ends)."""
        return [StepIntegral("expelled_volume", integral(self.osculum_flux), rule=self.rule),
                StepIntegral("outflow_volume", integral(self.consistent_outflow), rule=self.end_rule),
                StepIntegral("outflow_surface_volume", integral(self.outflow_flux), rule=self.rule),
                StepIntegral("water_left_sponge", self.seepage_rate, rule=self.end_rule)]


@dataclasses.dataclass(frozen=True)
class VolumeCheck:
    """The volume bookkeeping of a finished sneeze, read from its time series (mm^3; in 2D mm^2 per
    mm depth): at the output ``index`` nearest the end of the canal contraction (the largest
    shrinkage), the decrease of the sponge volume, the water that left the body by then, their
    signed mismatch (water left - shrinkage) / shrinkage and its largest magnitude over the run;
    the solid volume's largest relative drift."""

    index: int
    shrinkage: float
    water_left: float
    mismatch: float
    max_mismatch: float
    solid_drift: float


def volume_check(series: dict, protocol) -> VolumeCheck:
    """:class:`VolumeCheck` of ``series`` (the driver's arrays) under ``protocol`` (``[protocol]``)."""
    canal_end = protocol.osculum_contraction_s + protocol.inflation_s + protocol.canal_contraction_s
    k = int(np.argmin(np.abs(series["t"] - canal_end)))
    shrink = series["sponge_volume"][0] - series["sponge_volume"]
    solid = series["solid_volume"]
    return VolumeCheck(index=k, shrinkage=float(shrink[k]), water_left=float(series["water_left_sponge"][k]),
                       mismatch=float((series["water_left_sponge"][k] - shrink[k]) / shrink[k]),
                       max_mismatch=float(np.abs(series["water_left_sponge"] - shrink).max() / shrink[k]),
                       solid_drift=float(np.abs(solid - solid[0]).max() / solid[0]))


def sneeze_columns(units, dim: int, copies: int = 1) -> list[Column]:
    """The time series of a ``dim``-dimensional sneeze in physical units
    (:class:`porodolfinx.sneeze.Units`; volumes in mm^3, in 2D per mm of depth), with the units
    written to units.json. A model of 1/``copies`` of the bath (mirror planes) reports the
    whole sponge: volumes, energies, powers and the vertical momentum times ``copies``; the
    horizontal momenta are the modelled part's (the whole body's vanish by symmetry)."""
    momentum = units.density * MM ** 3 * MM / units.time  # kg m/s
    energy = units.stress * MM ** 3 * copies  # J
    vertical = dim - 1

    def momentum_column(name: str, axis: int) -> Column:
        whole = copies == 1 or axis == vertical
        unit = "kg m/s" + ("" if whole else " (of the modelled part)")
        return Column(name if axis == 0 else f"{name}_{axis}", momentum * (copies if whole else 1), unit)

    columns = [Column("t", units.time, "s"),
               Column("expelled_volume", copies, "mm^3 (2D: mm^2, i.e. mm^3 per mm of depth)"),
               Column("outflow_volume", copies, "mm^3 (consistent flux)"),
               Column("outflow_surface_volume", copies, "mm^3 (surface integral)")]
    columns += [Column(name, copies, "mm^3") for name in ("sponge_volume", "solid_volume", "sponge_solid",
                                                          "water_left_sponge")]
    columns += [momentum_column(name, axis) for axis in range(dim) for name in ("M_s", "M_f", "M")]
    columns += [Column("E", energy, "J"), Column("dissipation", energy / units.time, "W"),
                Column("muscle_power", energy / units.time, "W"),
                Column("osculum_tension", 1.0, "tissue modulus"), Column("wall_tension", 1.0, "tissue modulus"),
                Column("newton_iterations"), Column("krylov_iterations")]
    return columns
