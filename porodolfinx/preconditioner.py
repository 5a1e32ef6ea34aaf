"""Block preconditioner of the Newton systems (docs/formulation.md, section 6), built on PCFIELDSPLIT.

The Jacobian of one step has the fields labels L = (xi, phi),
velocities U = (u_f, u_s) and the multiplier (mu, or the projected pressure p). The
preconditioner is a block lower-triangular (``multiplicative``) field split on a
preconditioning matrix P assembled from its own forms:

* labels: the Jacobian's own label block (mass / dt plus transport);
* velocities: the velocity block of the Jacobian with the labels eliminated through
  their linearised update, delta xi = -(theta/c) grad X delta u_s and delta phi =
  -(theta/c) grad Y delta u_f (`evolution_X`; c the scheme's factor of the new level in
  its rates, theta the new level's weight in the state the other terms are evaluated at:
  1/dt and 1/2 for the midpoint rule, a0/dt and 1 for BDF2, :mod:`porodolfinx.schemes`).
  This carries the elastic stiffness (theta^2/c) C, the friction and the inertia, and is
  solved by algebraic multigrid.
  Transported labels (``fieldsplit_velocity_label_transport``, on in 2D): that update leaves
  out the transport of the increment, c delta xi + theta (grad delta xi u_s + H delta u_s) = 0,
  which matters where a step moves the solid by a fair part of a cell (lag |u_s| / h, lag =
  theta/c), so at large dt on fine meshes. In the variable y = -delta xi / lag the update is
  exact and local, delta u_s = H^-1 (y + lag grad y u_s): the velocity block of P is the
  Jacobian's with delta xi = -lag y and that delta u_s (unknowns u_f and y), solved by the same
  AMG, and delta u_s = M^-1 B y after it (B the form of that map, M the mass matrix; CG with
  Jacobi, ``fieldsplit_velocity_mass_``). With exact block solves this is the label block's
  exact Schur complement up to the mass projection: walled 2D box, dt = 1e4, 8 cells, 6-7
  GMRES iterations against 6-7 with the exact Schur complement and 13-45 with the update
  (scipy, dense). With the AMG and the exact 2D label solve: 8.2, 9.2 and 11.1 Krylov iterations
  per Newton iteration on 8, 16 and 32 cells, where the update gave 23.6, 44.2 and 81.2
  (benchmarks/results/preconditioner_walls.md).
  Translations (``fieldsplit_velocity_translations``, on where no Dirichlet condition holds a
  velocity: the periodic box): after the AMG, a Galerkin correction on the 2d constant
  translations of water and solid (:class:`TranslationCorrection`). Their common translation
  is resisted by inertia alone, whose weight falls as 1/dt; at dt = 1e4 (BDF2, every solve to
  1e-8) the periodic box took 11.5 instead of 80.7 Krylov iterations per Newton iteration in
  2D, 12.4 instead of 300 (no convergence) in 3D (benchmarks/results/preconditioner_dt.md);
* mu (doubly incompressible): the Schur complement of the constraint
  div(g u_f + (1-g) u_s) = 0 (`eq_incompress_constraint`). With the local velocity block
  A = [[rho_f g c + theta K + v k^2, -theta K], [-theta K, rho_s c + theta K + e k^2]],
  e = (theta^2/c) M_L (M_L the longitudinal modulus; midpoint: dt/4), v = 2 theta mu_f g
  (the water's viscosity, ``[model] viscosity``) and b = (g, 1-g), its symbol
  S(k) = k^2 b.A^-1.b is a ratio of quadratics in k^2, whose partial fractions give

      S^-1 = (c0 L)^-1 + (n0/B M + n1/B L)^-1 + w M^-1,

  c0 = b.A0^-1.b (A0: A at k = 0; the paper's elliptic equation for mu), L the Laplacian
  and M the mass matrix: a Poisson part, a screened-Poisson correction, and with viscosity
  the Cahouet-Chabard part w M^-1 (w = v e / n1; in free water w = v, the Stokes
  pressure's mass matrix) applied with the lumped mass. The Poisson and screened parts are
  one AMG cycle each. Without the viscous part the sneeze's bath (Stokes flow at its steps
  of thousands of elastic times) stalled the Krylov solve.
  Darcy product (``fieldsplit_mu_darcy_product``, on): the screened part's Laplacian (n1/B) L
  is assembled as B_f D_f^-1 B_f^T, B_f the constraint's water part int g delta u_f . grad q
  and D_f the lumped (HRZ: diagonal times sum / trace of the element mass) water mass weighted
  by g^2 B / n1, so the continuous symbol is the same (where friction dominates, g^2 / (theta K) L:
  the permeability-weighted Laplacian) but it is discretised through the water's velocity space.
  Where the friction jumps (a valve, a dermal layer), a continuous P2 water velocity cannot jump
  with it, and the nodes next to the jump take the high friction: the P1 Laplacian weighted
  pointwise does not see that, B_f D_f^-1 B_f^T does. Walled box with a layer and a ball of
  friction C times the rest's (benchmarks/preconditioner_contrast.py), BDF2 at dt = 1e4, 3D, 4
  cells, every block but this one solved exactly (LU), 2 ranks: C = 1e6 took 28.9 Krylov
  iterations per Newton iteration against 300 (every solve at its limit) with the pointwise
  Laplacian (tests/test_preconditioner.py).
  (Weighting the P1 Laplacian by 1 / each cell's mean friction did worse than pointwise: 2D,
  16 cells, exact velocity solves, C = 1e6: 44.1 against 31.9.) The velocity split's AMG is
  not robust yet: with it, the same 3D box took 300 (the limit) and 2D 46.8 against 20.4 exact.
  What it is not robust to is friction that varies inside a cell: the box's edges (0.01 wide)
  are far below the cell size, and where they cut a cell the water's friction mass
  int K u_f . v_f is ill-conditioned (3D, 4 cells, C = 1e6: Jacobi-scaled condition number
  2.4e4; in the relative-velocity variables the rest of the velocity block is the contrast-1
  one to round-off, so the friction transform cannot help; hypre's Euclid and Schwarz smoothers
  on the finest level did not either). With the edges one cell wide (``--edges cells``) 2D
  takes at most 18.1 Krylov iterations per Newton iteration on 16-64 cells at any contrast, 3D
  walled 19.4 at C = 1 and 23.1 at C = 1e3 on 8 cells but 45.0 at C = 1e6. The sponge's valves
  are such jumps in 3D (the dermis and its transitions 0.1 mm, the 3D default's cells 0.15 mm
  there, the 2D default's 0.075): in the coarse 3D sneeze's first cycle the closed-ostia steps
  took 39.8 Krylov iterations per Newton iteration against 21.6 open, 17.5 against 12.5 with LU
  on the velocity split;
* compressible matrix: the projected pressure p is algebraic (a mass block), split after
  the labels and before the velocities. The velocity block does not carry the
  pore-pressure stiffness (dt^2 beta / h^2 relative to the inertia), so the counts of
  this model grow under refinement at large dt (benchmarks/preconditioner.md).

The velocity block is renumbered node by node (:class:`NodalVelocity`) so that hypre's
BoomerAMG coarsens each of the 2d components separately (``num_functions``); the
off-diagonal blocks of the triangular sweep are the Jacobian's own
(``pc_fieldsplit_off_diag_use_amat``: P itself is block diagonal).

Friction transform (``fieldsplit_velocity_friction_transform``, on in 2D): a per-component
AMG coarsens u_f and u_s apart, so its coarse space moves u_s against a fixed u_f and
meets the friction K even for the common motion u_f = u_s, which the friction does not
resist. With A = [[F + K, -K], [-K, S + K]] (F: the water's inertia and viscosity, S: the
matrix's inertia and elasticity) and u_f = w + beta u_s, the transformed block
T^T A T is [[F + K, F], [F, F + S]] where beta = 1: the solid block then carries the
mixture's inertia and elasticity, not the friction. beta = K / (F + K) node by node (from
the diagonal entries), so free water (K = 0) keeps its variables (there the viscous F would
couple w and u_s). Coarse 2D pumping sneeze, 2 ranks, ostia closed (friction 1000 times
the tissue's): 64.5 instead of 128.8 Krylov iterations per Newton iteration (exact velocity
solves, serial: 31), open 28 as before (benchmarks/results/friction_transform.md). In the
coarse 3D sneeze (1.5 cells across the wall) 131.8 against 131.4 without it with the ostia
closed, and the run 12 % slower; with exact velocity solves the closed steps still take
60-86 per Newton iteration there (100-190 with the AMG, 15-30 open), so in 3D the other
splits share the cost (issue 13). It is off in 3D (on the full patterns four runs of that
first cycle with it gave 88.6 Krylov iterations per Newton iteration three times and 94.7
once, 90.7 without, three times: a gain within its own run-to-run spread).

P and the screened Schur part, like the Jacobian, are assembled on the constrained pattern
cut to the component blocks their forms couple (:mod:`porodolfinx.sparsity`): P holds no
blocks between splits, a label's components only themselves.

With exact Schur complements P^-1 J would be unipotent (two GMRES iterations); with
these approximations and exact block solves the doubly incompressible model takes 8-12,
with one AMG cycle per block 18-23 (benchmarks/preconditioner.md).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import dolfinx_mpc
import numpy as np
import scipy.sparse
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .boundary import dirichlet_dofs
from .forms import Fields
from .layout import LAYOUT

SPLITS_DOUBLY = ("labels", "velocity", "mu")
SPLITS_COMPRESSIBLE = ("labels", "p", "velocity")
FIELDS_OF_SPLIT = {"labels": ("xi", "phi"), "velocity": ("u_f", "u_s"), "mu": ("lam",), "p": ("lam",)}
# the Krylov solve's absolute tolerance over Newton's atol: the update it gives brings Newton's
# residual below atol; at 0.01, the coarse 3D sneeze's closed-ostia steps spent about 290 of
# their 400 Krylov iterations on the last Newton iteration's solve, grinding to 1e-13
LINEAR_ATOL_FRACTION = 0.3
# the velocity split in the transported-label variable up to this dimension: in the coarse 3D
# sneeze (first cycle, 2 ranks) its mass solve made the run 20 % slower for a Krylov count within
# the run-to-run spread (3326-3868 against 3487-3904), the solid's steps there being a small
# fraction of a cell
LABEL_TRANSPORT_MAX_DIM = 2
SCREENING_FLOOR = 1e-8  # B >= this times d1 (1 - c_inf/c0 without viscosity; at 0 the screened part vanishes)


def block_options(newton_atol: float, dim: int, rtol: float = 1e-8) -> dict[str, str]:
    """Tuned defaults of the block solver (keys relative to the Newton solver's prefix) on a
    mesh of dimension ``dim``; the Krylov solve stops at ``rtol`` relative or at
    :data:`LINEAR_ATOL_FRACTION` of the Newton tolerance ``newton_atol``."""
    # classical coarsening and interpolation: with HMIS, ext+i and aggressive coarsening the
    # counts grew 14% per refinement in 2D, with these 9% (benchmarks/preconditioner.py)
    amg = {"pc_type": "hypre", "pc_hypre_type": "boomeramg", "pc_hypre_boomeramg_strong_threshold": "0.5",
           "pc_hypre_boomeramg_coarsen_type": "Falgout", "pc_hypre_boomeramg_interp_type": "classical",
           "pc_hypre_boomeramg_agg_nl": "0"}
    options = {"ksp_type": "fgmres", "ksp_rtol": f"{rtol:g}", "ksp_atol": f"{LINEAR_ATOL_FRACTION * newton_atol:g}",
               "ksp_max_it": "300",
               "ksp_gmres_restart": "150", "pc_type": "fieldsplit", "pc_fieldsplit_type": "multiplicative",
               "pc_fieldsplit_off_diag_use_amat": "true"}  # the true couplings in the triangular sweep
    for split in ("labels", "p"):  # ILU(0) on overlapping subdomains (block Jacobi dropped the
        # couplings across ranks: 16 instead of 12 iterations on 2 ranks)
        options.update({f"fieldsplit_{split}_pc_type": "asm", f"fieldsplit_{split}_pc_asm_overlap": "1",
                        f"fieldsplit_{split}_sub_pc_type": "ilu"})
    options["fieldsplit_p_ksp_type"] = "preonly"  # a mass matrix
    # the labels' block is mass plus transport; where the transport dominates (a step of many
    # cells' travel: free water at large dt) one ILU sweep is far from its inverse. GMRES to 1e-2
    # (one or two sweeps where the mass dominates): in the 3D sneeze 27-34 instead of 42-47 outer
    # iterations; on the periodic box (benchmarks/results/preconditioner_dt.md) 2D midpoint 109
    # instead of 176 at dt = 1e4, 2D BDF2 88 at 1e3 (one sweep: no convergence), but 3D BDF2
    # 59 and 146 instead of 43 and 119 at 1e2 and 1e3
    # 3D BDF2 at dt = 1e4 (benchmarks/results/preconditioner_contrast.md, walled box with friction
    # contrast, edges one cell wide): to 1e-2, single outer solves took 130-168 iterations where the
    # others took 15-40 (8 cells, C = 100: 54.9 per Newton iteration); to 1e-5 21.5, as with LU
    # (21.4). The coarse 3D sneeze's first cycle: 1815 Krylov iterations against 1823, 80.1 s
    # against 92.2 (the same within this VM's spread)
    options.update({"fieldsplit_labels_ksp_type": "gmres", "fieldsplit_labels_ksp_rtol": "1e-5",
                    "fieldsplit_labels_ksp_max_it": "100"})
    if dim <= 2:
        # an exact label solve (MUMPS): at steps of many cells' travel (CFL ~ 1/h) GMRES with
        # ILU(0) falls behind (walled box at dt = 1e4, 32 cells: 51.5 instead of 11.1 Krylov
        # iterations per Newton iteration; the 2D sponge's closed-ostia step did not converge)
        options.update({"fieldsplit_labels_ksp_type": "preonly", "fieldsplit_labels_pc_type": "lu",
                        "fieldsplit_labels_pc_factor_mat_solver_type": "mumps"})
    else:
        # the GMRES above at its 100 iterations has done what it can for the outer FGMRES
        # (converged_maxits): it does not fail the Newton step as a split that cannot reach its
        # tolerance would (``..._fieldsplit_labels_ksp_converged_maxits false`` restores that)
        options["fieldsplit_labels_ksp_converged_maxits"] = "true"
    options["fieldsplit_velocity_ksp_type"] = "preonly"
    # delta u_s from the transported-label variable y: a mass solve (module docstring)
    options.update({"fieldsplit_velocity_mass_ksp_type": "cg", "fieldsplit_velocity_mass_pc_type": "jacobi",
                    "fieldsplit_velocity_mass_ksp_rtol": "1e-6", "fieldsplit_velocity_mass_ksp_max_it": "100"})
    options["fieldsplit_velocity_nodal_ksp_type"] = "preonly"
    options.update({f"fieldsplit_velocity_nodal_{key}": value for key, value in amg.items()})
    # the velocity block in the variables (u_f - beta u_s, u_s) (module docstring; coarse sneezes
    # with the ostia closed, benchmarks/results/friction_transform.md): 2D 64.5 instead of 128.8
    # Krylov iterations per Newton iteration; 3D 131.8 against 131.4, the run 12 % slower
    options["fieldsplit_velocity_friction_transform"] = "true" if dim == 2 else "false"
    if dim == 3:
        # two sweeps of l1-scaled hybrid Gauss-Seidel: 15-16 instead of 22-26 iterations on the
        # 27k cube, 1-to-2-rank speed-up 1.70 instead of 1.52 (in 2D: 33% dearer, no fewer)
        options.update({"fieldsplit_velocity_nodal_pc_hypre_boomeramg_relax_type_all": "l1scaled-SOR/Jacobi",
                        "fieldsplit_velocity_nodal_pc_hypre_boomeramg_grid_sweeps_all": "2"})
    options["fieldsplit_mu_ksp_type"] = "preonly"
    for part in ("laplace", "screened"):
        options[f"fieldsplit_mu_{part}_ksp_type"] = "preonly"
        options.update({f"fieldsplit_mu_{part}_{key}": value for key, value in amg.items()})
    return options


def longitudinal_modulus(model_cfg, dim: int) -> float:
    """Small-strain modulus of compression waves of the potential: alpha + 2 (d-1)/d shear
    (units of the elastic modulus; 1D: alpha)."""
    return model_cfg.alpha + 2.0 * (dim - 1) / dim * model_cfg.shear


def lumping_factor(cell: str, degree: int) -> float:
    """The reference element's Lagrange mass matrix M: sum(M) / trace(M), the factor that turns its
    diagonal into the row-sum-preserving (HRZ) lumped mass (P2: 1.58 on triangles, 1.94 on
    tetrahedra). The lumped mass is the one whose inverse acts like M^-1 on smooth fields."""
    import basix

    cell_type = basix.cell.string_to_type(cell)
    element = basix.create_element(basix.ElementFamily.P, cell_type, degree, basix.LagrangeVariant.gll_warped)
    points, weights = basix.make_quadrature(cell_type, 2 * degree)
    values = element.tabulate(0, points)[0, :, :, 0]
    mass = values.T @ (weights[:, None] * values)
    return float(mass.sum() / np.trace(mass))


def _configured_ksp(prefix: str, comm) -> PETSc.KSP:
    """A KSP under ``prefix`` that reads its options now (while the solver's defaults are set)."""
    ksp = PETSc.KSP().create(comm)
    ksp.setOptionsPrefix(prefix)
    ksp.setFromOptions()
    return ksp


class InnerSolveError(RuntimeError):
    """An inner solve of the block preconditioner failed (petsc4py passes it through KSPSolve)."""


def reason_name(reason: int) -> str:
    """A KSP converged reason as PETSc's name (e.g. DIVERGED_MAX_IT)."""
    names = {value: key for key, value in vars(PETSc.KSP.ConvergedReason).items() if key.isupper()}
    names[-11] = "DIVERGED_PC_FAILED"  # petsc4py 3.18 still calls it DIVERGED_PCSETUP_FAILED
    return f"{names.get(reason, 'UNKNOWN')} ({reason})"


def _check_inner(ksp: PETSc.KSP, owner) -> None:
    """Record and raise the failure of an inner solve (PETSc turns the exception into an
    error of the outer solve, which the Newton loop reports with ``owner.failure``)."""
    reason = ksp.getConvergedReason()
    if reason < 0:
        owner.failure = (f"inner solve {ksp.getOptionsPrefix()} failed: KSP reason {reason_name(reason)} after "
                         f"{ksp.getIterationNumber()} iterations")
        raise InnerSolveError(owner.failure)


class SchurSum:
    """PCPYTHON context: y = -(P1^-1 + P2^-1 + D) x, the Poisson and screened-Poisson parts of
    the multiplier's Schur complement and, with the water's viscosity, its viscous part D, a
    diagonal (negative definite: the minus sign)."""

    def __init__(self, screened: PETSc.Mat, prefix: str, owner, viscous: PETSc.Vec | None = None):
        self.screened = screened
        self.viscous = viscous  # the weighted inverse lumped mass, refreshed by the owner's assemble()
        self.owner = owner  # the BlockPreconditioner, told of a failed inner solve
        self.ksps = [_configured_ksp(prefix + name + "_", screened.getComm()) for name in ("laplace", "screened")]
        self.work = screened.createVecLeft()

    def setUp(self, pc):
        _, laplace = pc.getOperators()
        for ksp, matrix in zip(self.ksps, (laplace, self.screened)):
            ksp.setOperators(matrix)
            ksp.setUp()

    def apply(self, pc, x, y):
        first, second = self.ksps
        first.solve(x, y)
        second.solve(x, self.work)
        for ksp in self.ksps:
            _check_inner(ksp, self.owner)
        y.axpy(1.0, self.work)
        if self.viscous is not None:
            self.work.pointwiseMult(self.viscous, x)
            y.axpy(1.0, self.work)
        y.scale(-1.0)


class NodalVelocity:
    """PCPYTHON context for the velocity split: the split's rows renumbered node by node
    (u_f and u_s components of one node adjacent, block size 2d), so that algebraic
    multigrid sees the vector structure (hypre: one function per component); with
    ``friction_transform``, solved in the variables (w, u_s), u_f = w + beta u_s (module
    docstring)."""

    def __init__(self, row_order: np.ndarray, column_map: np.ndarray, block_size: int, prefix: str, comm, owner,
                 friction_transform: bool = False):
        self.owner = owner
        self.row_order = row_order  # new local row i is the split's local row row_order[i]
        self.column_map = column_map  # split's global column -> blocked global column
        self.block_size = block_size
        self.friction_transform = friction_transform
        self.blocked = None
        self.transform = self.transformed = None  # T and T^T blocked T
        self.beta = None  # (nodes, d): u_f = w + beta u_s
        self.ksp = _configured_ksp(prefix, comm)

    def setUp(self, pc):
        _, P = pc.getOperators()
        indptr, indices, values = P.getValuesCSR()
        first = self.blocked is None
        if first:
            # the renumbered pattern once, carrying each entry's position (the pattern is fixed)
            n, N = P.getLocalSize()[0], P.getSize()[0]
            positions = np.arange(values.size, dtype=np.float64)
            local = scipy.sparse.csr_matrix((positions, indices, indptr), shape=(n, N))[self.row_order]
            local.indices = self.column_map[local.indices]
            local.has_sorted_indices = False
            local.sort_indices()
            self.gather = local.data.astype(np.int64)
            self.pattern = (local.indptr.astype(PETSc.IntType), local.indices.astype(PETSc.IntType))
            blocked_values = values[self.gather]
            self.blocked = PETSc.Mat().createAIJ(((n, N), (n, N)), bsize=self.block_size,
                                                 csr=(*self.pattern, blocked_values), comm=pc.comm)
            self.x, self.y = self.blocked.createVecs()
        else:
            blocked_values = values[self.gather]
            self.blocked.zeroEntries()
            self.blocked.setValuesCSR(*self.pattern, blocked_values)
            self.blocked.assemble()
        if self.friction_transform:
            self._transform(blocked_values)
        if first:  # later set-ups change the matrices' values only
            self.ksp.setOperators(self.transformed if self.friction_transform else self.blocked)
        self.ksp.setUp()

    def _transform(self, blocked_values: np.ndarray) -> None:
        """beta of every node and component from the blocked matrix's entries (``blocked_values``
        on ``self.pattern``), T = I + beta on each (u_f row, u_s column) of a node, and
        T^T blocked T. The positions of the entries read and T's pattern are found once."""
        dim = self.block_size // 2
        if self.transform is None:
            self._transform_pattern(dim)
        diagonal, coupling = (np.where(positions >= 0, blocked_values[positions], 0.0)
                              for positions in (self.diagonal_positions, self.coupling_positions))
        beta = np.zeros_like(diagonal)
        positive = diagonal > 0  # rows with a zero diagonal (none assembled) keep their variables
        beta[positive] = np.clip(-coupling[positive] / diagonal[positive], 0.0, 1.0)
        self.beta = beta
        t_values = np.ones(self.t_pattern[1].size)
        t_values[self.beta_slots] = beta.ravel()
        if self.transform is None:
            self.transform = PETSc.Mat().createAIJ(self.blocked.getSizes(), bsize=self.block_size,
                                                   csr=(*self.t_pattern, t_values), comm=self.blocked.getComm())
            self.transformed = self.blocked.PtAP(self.transform)
        else:
            self.transform.setValuesCSR(*self.t_pattern, t_values)
            self.transform.assemble()
            self.blocked.PtAP(self.transform, result=self.transformed)

    def _transform_pattern(self, dim: int) -> None:
        """Where, in the blocked values, each u_f row's diagonal and its same-node u_s coupling
        sit (-1: not in the pattern), as (nodes, d) arrays; T's CSR pattern and the slots of beta in it."""
        indptr, indices = self.pattern
        n = indptr.size - 1
        first = self.blocked.getOwnershipRange()[0]
        rows = np.repeat(np.arange(n), np.diff(indptr))
        for name, offset in (("diagonal_positions", 0), ("coupling_positions", dim)):
            positions = np.full(n, -1, dtype=np.int64)
            hit = indices == rows + first + offset
            positions[rows[hit]] = np.flatnonzero(hit)
            setattr(self, name, positions.reshape(-1, self.block_size)[:, :dim])
        # T's rows: the identity, and beta in the u_s column of each u_f row
        starts = np.arange(n // self.block_size)[:, None] * self.block_size
        t_rows = np.concatenate([np.arange(n), (starts + np.arange(dim)).ravel()])
        t_columns = np.concatenate([np.arange(n), (starts + dim + np.arange(dim)).ravel()]) + first
        order = np.lexsort((t_columns, t_rows))
        t_indptr = np.concatenate(([0], np.cumsum(np.bincount(t_rows, minlength=n)))).astype(PETSc.IntType)
        self.t_pattern = (t_indptr, t_columns[order].astype(PETSc.IntType))
        slot_of = np.empty_like(order)
        slot_of[order] = np.arange(order.size)
        self.beta_slots = slot_of[n:]  # the beta entries were appended after the identity's n

    def apply(self, pc, x, y):
        self.x.array[:] = x.array_r[self.row_order]
        dim = self.block_size // 2
        if self.friction_transform:  # the right-hand side T^T x: the u_s rows gain beta times the u_f rows
            nodal = self.x.array.reshape(-1, self.block_size)
            nodal[:, dim:] += self.beta * nodal[:, :dim]
        self.ksp.solve(self.x, self.y)
        _check_inner(self.ksp, self.owner)
        if self.friction_transform:  # back: u_f = w + beta u_s
            nodal = self.y.array.reshape(-1, self.block_size)
            nodal[:, :dim] += self.beta * nodal[:, dim:]
        y.array[self.row_order] = self.y.array_r


class TranslationCorrection:
    """PCPYTHON context for the velocity split: ``inner`` (the AMG), then a Galerkin correction
    on the 2d constant translations of water and solid, y += Z (Z^T P Z)^-1 Z^T (x - P y). Where
    nothing anchors the phases (the periodic box) their common translation is resisted by
    inertia alone, whose weight falls as 1/dt, and one AMG cycle leaves most of its error."""

    def __init__(self, inner, columns: list[np.ndarray], comm):
        self.inner = inner
        self.columns = columns  # local positions in the split of each translation's component
        self.comm = comm
        self.Z = None

    def setUp(self, pc):
        self.inner.setUp(pc)
        _, P = pc.getOperators()
        if self.Z is None:
            self.Z = []
            for positions in self.columns:
                z = P.createVecRight()
                z.array[positions] = 1.0
                self.Z.append(z)
            self.work = P.createVecLeft()
            self.basis = np.column_stack([z.array_r for z in self.Z])  # Z's owned rows
        coarse = np.empty((len(self.Z), len(self.Z)))
        for j, z in enumerate(self.Z):
            P.mult(z, self.work)
            coarse[:, j] = self.comm.allreduce(self.basis.T @ self.work.array_r)
        self.coarse = coarse
        self.P = P

    def apply(self, pc, x, y):
        self.inner.apply(pc, x, y)
        self.P.mult(y, self.work)
        self.work.aypx(-1.0, x)  # x - P y
        # one reduction for the 2d products (the additive form, Z^T x, cost 10-30 % more iterations)
        weights = np.linalg.solve(self.coarse, self.comm.allreduce(self.basis.T @ self.work.array_r))
        y.array[:] += self.basis @ weights


class TransportedLabelVelocity:
    """PCPYTHON context for the velocity split with the labels' transport: ``inner`` solves P's
    velocity block, whose solid unknown is y = -delta xi / lag, then delta u_s = M^-1 B y
    (module docstring); ``transform`` is [B, M] on the u_s rows, at local ``positions`` of the split."""

    def __init__(self, inner, transform, positions: np.ndarray, prefix: str, owner):
        self.inner = inner
        self.transform = transform  # refreshed in place by the owner's assemble()
        self.positions = positions
        self.owner = owner
        B, M = transform
        self.ksp = _configured_ksp(prefix, B.getComm())
        self.y, self.rhs = B.createVecs()
        self.solid = M.createVecLeft()

    def setUp(self, pc):
        self.inner.setUp(pc)
        self.ksp.setOperators(self.transform[1])
        self.ksp.setUp()

    def apply(self, pc, x, y):
        self.inner.apply(pc, x, y)
        B, _ = self.transform
        self.y.array[:] = y.array_r[self.positions]
        B.mult(self.y, self.rhs)
        self.ksp.solve(self.rhs, self.solid)
        _check_inner(self.ksp, self.owner)
        y.array[self.positions] = self.solid.array_r


@dataclasses.dataclass(frozen=True)
class BlockProblem:
    """What the block preconditioner reads of the discretisation
    (:meth:`porodolfinx.timestepping.TimeStepper.block_problem`): the model and scheme, the state
    the scheme evaluates the step at, the Jacobian (UFL), the constrained space and the mixed space
    it came from with its collapsed fields, the Dirichlet conditions, the constraint, the
    communicator, the options prefix, and three helpers of the discretisation (the owned dofs of
    named fields, the component pairs a form couples, the component of every dof)."""

    model: object
    scheme: object
    evaluation_state: object
    jacobian: object
    space: object
    mixed_space: object
    collapsed: dict
    bcs: list
    mpc: object
    comm: object
    prefix: str
    owned_dofs: Callable
    coupled_blocks: Callable
    component: np.ndarray


class BlockPreconditioner:
    """The preconditioning matrix, index sets and sub-solvers of one discretised step (``problem``,
    a :class:`BlockProblem`)."""

    def __init__(self, problem: BlockProblem):
        self.problem = problem
        model = problem.model
        self.doubly = model.doubly
        self.splits = SPLITS_DOUBLY if self.doubly else SPLITS_COMPRESSIBLE
        mid = problem.evaluation_state
        self.scheme = problem.scheme
        schur = self._schur_coefficients(model, mid) if self.doubly else None
        # the velocity split in the transported-label variable (module docstring); read here, as
        # P's form depends on it: the command line's option, else on up to 2D
        self.label_transport = PETSc.Options().getBool(
            problem.prefix + "newton_fieldsplit_velocity_label_transport", model.dim <= LABEL_TRANSPORT_MAX_DIM)
        self.transform_forms = (self._velocity_transform_forms(model, problem.space, mid)
                                if self.label_transport else None)
        self.P_form = fem.form(self._preconditioner_form(model, problem.jacobian, mid, schur))
        # the screened part's Laplacian as the discrete Darcy operator B_f D_f^-1 B_f^T (module docstring)
        self.darcy_product = self.doubly and PETSc.Options().getBool(
            problem.prefix + "newton_fieldsplit_mu_darcy_product", True)
        self.screened_form = (fem.form(self._screened_form(model, problem.space, schur, not self.darcy_product))
                              if self.doubly else None)
        self.darcy_forms = self._darcy_forms(model, problem.space, mid, schur) if self.darcy_product else None
        self.viscous_form = None  # the lumped mass weighted by 1/w of the Schur's viscous part
        if self.doubly and schur[3] is not None:
            q = Fields.of(ufl.TestFunction(problem.space)).lam
            self.viscous_form = fem.form(schur[3] * q * model.dx)
        self.local_rows = {split: problem.owned_dofs(FIELDS_OF_SPLIT[split]) for split in self.splits}
        start = problem.mixed_space.dofmap.index_map.local_range[0] * problem.mixed_space.dofmap.index_map_bs
        # owned global rows of each split, and of u_s for the velocity transform (sorted, as MPIAIJ
        # sub-matrices need)
        self.index_sets = {split: PETSc.IS().createGeneral((rows + start).astype(PETSc.IntType), comm=problem.comm)
                           for split, rows in self.local_rows.items()}
        self.is_solid_velocity = PETSc.IS().createGeneral((problem.owned_dofs(("u_s",)) + start).astype(PETSc.IntType),
                                                          comm=problem.comm)
        self.failure = ""  # set by an inner solve that failed
        self.split_solvers = {}  # name -> KSP, once configure() has defined the splits

    # -- forms ---------------------------------------------------------------------------
    def _preconditioner_form(self, model, J, mid: Fields, schur):
        """P from the stepper's Jacobian ``J`` (a UFL form) at the scheme's state ``mid``."""
        dim = model.dim
        test, trial = sorted(J.arguments(), key=lambda argument: argument.number())
        d, v = Fields.of(trial), Fields.of(test)
        d_xi, d_phi, d_uf, d_us, d_lam = d.xi, d.phi, d.u_f, d.u_s, d.lam
        eta_s, eta_f, v_f, v_s, q = v.xi, v.phi, v.u_f, v.u_s, v.lam
        dt = model.dt
        # the linearised label update of one step: c delta xi + theta (grad delta xi u_s + H delta u_s)
        # = 0 (c the rate's factor of the new level, theta the new level's weight in the evaluated
        # state; midpoint: 1/dt and 1/2)
        lag = self.scheme.new_weight / self.scheme.new_coefficient(dt)
        phi_eliminated = -lag * model.fluid(mid).transport * d_uf  # the transport of delta phi left out
        if self.label_transport:
            # in the variable y = -delta xi / lag (the u_s slot of the trial function) the update
            # is exact and local: delta u_s = H^-1 (y + lag grad y u_s) (solid_velocity_of)
            xi_eliminated = -lag * d_us
            d_us = self.solid_velocity_of(model, mid, d_us)
        else:  # the transport of delta xi left out: delta xi = -lag H delta u_s
            xi_eliminated = -lag * model.solid(mid).transport * d_us
        labels_only = LAYOUT.vector(dim, dict(xi=d_xi, phi=d_phi))
        form = ufl.replace(J, {trial: labels_only, test: LAYOUT.vector(dim, dict(xi=eta_s, phi=eta_f))})
        velocity_rows = LAYOUT.vector(dim, dict(u_f=v_f, u_s=v_s))
        velocity = LAYOUT.vector(dim, dict(xi=xi_eliminated, phi=phi_eliminated, u_f=d_uf, u_s=d_us))
        form += ufl.replace(J, {trial: velocity, test: velocity_rows})
        if not self.doubly:
            # the pressure's own rows (a mass matrix). Its stiffness in the velocity rows,
            # A_Up A_pp^-1 A_pL A_LL^-1 A_LU, is a grad-div through two L2 projections; the
            # unprojected (broken) grad-div penalises element-scale modes the projection does
            # not and did worse than leaving it out (see the module docstring)
            form += ufl.replace(J, {trial: LAYOUT.vector(dim, dict(lam=d_lam)), test: LAYOUT.vector(dim, dict(lam=q))})
        else:
            c0 = schur[0]
            form += c0 * ufl.inner(ufl.grad(d_lam), ufl.grad(q)) * model.dx
        return form

    def solid_velocity_of(self, model, mid: Fields, y):
        """The solid velocity increment H^-1 (y + lag grad y u_s) of the transported-label
        variable y = -delta xi / lag (lag = theta / c; `evolution_X` linearised)."""
        lag = self.scheme.new_weight / self.scheme.new_coefficient(model.dt)
        return ufl.inv(model.solid(mid).transport) * (y + lag * ufl.grad(y) * mid.u_s)

    def _velocity_transform_forms(self, model, W, mid: Fields):
        """(B, M): int v_s . (H^-1 (y + lag grad y u_s)) and the u_s mass matrix, so that
        delta u_s = M^-1 B y."""
        y, v_s = Fields.of(ufl.TrialFunction(W)).u_s, Fields.of(ufl.TestFunction(W)).u_s
        return (fem.form(ufl.inner(self.solid_velocity_of(model, mid, y), v_s) * model.dx),
                fem.form(ufl.inner(y, v_s) * model.dx))

    def _schur_coefficients(self, model, mid):
        """(c0, mass and Laplacian coefficients of the screened part, the weight 1/w of the
        viscous part's lumped mass or None without viscosity) at the scheme's state."""
        g = model.porosity(mid)
        rate = self.scheme.new_coefficient(model.dt)  # midpoint: 1/dt; BDF2: a0/dt
        theta = self.scheme.new_weight
        # the water's inertia and any drag -D u_f on it alone (the osculum's plug)
        a_f = model.rho_f * g * rate + theta * sum(force.fluid_drag(model, mid) for force in model.forces
                                                   if hasattr(force, "fluid_drag"))
        a_s = model.solid_density(mid) * rate
        kappa = theta * model.friction_coefficient(mid)
        e = theta ** 2 / rate * longitudinal_modulus(model.cfg.model, model.coords.tensor_dim) * model.stiffness(mid)
        viscous = model.cfg.model.viscosity > 0
        # the viscous stress 2 mu_f g eps(u_f) on a compression wave: 2 mu_f g k^2
        v = theta * 2 * model.cfg.model.viscosity * g if viscous else 0
        # det A = d0 + d1 k^2 + d2 k^4 and b.adj(A).b = n0 + n1 k^2
        d0 = (a_f + kappa) * (a_s + kappa) - kappa**2
        d1 = e * (a_f + kappa) + v * (a_s + kappa)
        n0 = g**2 * (a_s + kappa) + 2 * g * (1 - g) * kappa + (1 - g) ** 2 * (a_f + kappa)
        n1 = g**2 * e + (1 - g) ** 2 * v
        c0 = n0 / d0
        # S^-1 = det A / (k^2 n) = 1 / (c0 k^2) + w + B / (n0 + n1 k^2), w = d2 / n1; without
        # viscosity B = e (a_f + kappa) (1 - c_inf / c0), c_inf = g^2 / (a_f + kappa)
        w = v * e / n1 if viscous else 0
        B = ufl.max_value(d1 - d0 * n1 / n0 - w * n0, SCREENING_FLOOR * d1)
        return c0, n0 / B, n1 / B, (1 / w if viscous else None)

    @staticmethod
    def _screened_form(model, V, schur, with_laplacian: bool = True):
        """The screened part: its mass and (``with_laplacian``) its weighted Laplacian."""
        _, mass, laplace, _ = schur
        lam, q = Fields.of(ufl.TrialFunction(V)).lam, Fields.of(ufl.TestFunction(V)).lam
        form = mass * lam * q
        if with_laplacian:
            form = form + laplace * ufl.inner(ufl.grad(lam), ufl.grad(q))
        return form * model.dx

    @staticmethod
    def _darcy_forms(model, V, mid, schur):
        """(B_f, M_f): the constraint's water part int g delta u_f . grad q (`eq_incompress_constraint`)
        and the water's mass weighted by g^2 / (n1/B), so that B_f M_f^-1 B_f^T is the screened
        part's Laplacian (n1/B) L, discretised through the water's velocity space."""
        d_uf, v_f = Fields.of(ufl.TrialFunction(V)).u_f, Fields.of(ufl.TestFunction(V)).u_f
        q = Fields.of(ufl.TestFunction(V)).lam
        g = model.porosity(mid)
        return (fem.form(ufl.inner(g * d_uf, ufl.grad(q)) * model.dx),
                fem.form(g ** 2 / schur[2] * ufl.inner(d_uf, v_f) * model.dx))

    # -- setup ---------------------------------------------------------------------------
    def create_matrices(self, pattern):
        """P and the screened Schur part (its mu block), zero, on the stepper's constrained
        sparsity ``pattern`` (:class:`porodolfinx.sparsity.CutPattern`) cut to the component
        blocks their forms couple; the stepper assembles them (:meth:`assemble`) with the
        first Jacobian."""
        problem = self.problem
        self.P = pattern.matrix(problem.coupled_blocks(self.P_form), problem.component)
        self.screened_full = self.screened = self.viscous = None
        self.transform_full = self.transform = None  # (B, M) on W, and on the u_s rows
        if self.transform_forms is not None:
            is_us = self.is_solid_velocity
            self.transform_full = [pattern.matrix(problem.coupled_blocks(form), problem.component)
                                   for form in self.transform_forms]
            self.transform = [full.createSubMatrix(is_us, is_us) for full in self.transform_full]
            self.mass_assembled = False
        if self.doubly:
            self.screened_full = pattern.matrix(problem.coupled_blocks(self.screened_form), problem.component)
            is_mu = self.index_sets["mu"]
            self.screened = self.screened_full.createSubMatrix(is_mu, is_mu)
            if self.darcy_product:
                self._create_darcy_product(pattern)
            if self.viscous_form is not None:
                self.viscous = self.screened.createVecLeft()
                # the mu rows the viscous part acts on: not Dirichlet (the bcs are fixed for the run)
                fixed = dirichlet_dofs(self.problem.bcs)
                self.viscous_rows = ~np.isin(self.local_rows["mu"], fixed)
        return self.P

    def assemble(self, assemble_into):
        """Re-assemble P (and the screened part, and B of the velocity transform) at the current
        state (M of the transform, a mass matrix, once)."""
        assemble_into(self.P_form, self.P)
        if self.transform_full is not None:
            for k in (0, 1) if not self.mass_assembled else (0,):
                assemble_into(self.transform_forms[k], self.transform_full[k])
                self.transform_full[k].createSubMatrix(self.is_solid_velocity, self.is_solid_velocity,
                                                       submat=self.transform[k])
            self.mass_assembled = True
        if self.doubly:
            assemble_into(self.screened_form, self.screened_full)
            target = self.screened_mass if self.darcy_product else self.screened
            self.screened_full.createSubMatrix(self.index_sets["mu"], self.index_sets["mu"], submat=target)
            if self.darcy_product:
                self._assemble_darcy_product(assemble_into)
        if self.viscous is not None:
            self._assemble_viscous()

    def _create_darcy_product(self, pattern) -> None:
        """B_f's and M_f's matrices on W and the screened matrix mass + B_f D_f^-1 B_f^T on the union
        of their patterns (the product's is the P1 one of cells sharing a vertex: a velocity node
        couples the multiplier's nodes of its cells), which later assemblies fill in place."""
        problem = self.problem
        self.water_rows = problem.owned_dofs(("u_f",))
        self.darcy_full, self.water_mass = (pattern.matrix(problem.coupled_blocks(form), problem.component)
                                            for form in self.darcy_forms)
        self.diagonal, self.scaling = self.water_mass.createVecLeft(), self.water_mass.createVecLeft()
        element = problem.collapsed["u_f"][0].ufl_element()
        self.lumping = lumping_factor(element.cell().cellname(), element.degree())
        # the product's pattern from the structure (the matrices hold explicit zeros until assembled)
        product = self._darcy_operator(np.ones(self.water_rows.size))
        self.screened_mass = self.screened
        self.screened = self.screened_mass.duplicate(copy=True)
        self.screened.axpy(1.0, product, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        product.destroy()

    def _darcy_operator(self, inverse_diagonal: np.ndarray) -> PETSc.Mat:
        """The mu block of B diag(s) B^T, B the assembled B_f on W and s ``inverse_diagonal`` on the
        u_f rows, 0 elsewhere: so the diagonal entries the assembly puts on Dirichlet and constrained
        rows drop out, and only B_f D_f^-1 B_f^T is left."""
        self.scaling.zeroEntries()
        self.scaling.array[self.water_rows] = inverse_diagonal
        scaled = self.darcy_full.duplicate(copy=True)
        scaled.diagonalScale(R=self.scaling)
        transposed = PETSc.Mat()
        self.darcy_full.transpose(transposed)  # into a new matrix (without one petsc4py transposes in place)
        full = scaled.matMult(transposed)
        is_mu = self.index_sets["mu"]
        product = full.createSubMatrix(is_mu, is_mu)
        for temporary in (scaled, transposed, full):
            temporary.destroy()
        return product

    def _assemble_darcy_product(self, assemble_into) -> None:
        """The screened matrix at the current state: mass + B_f D_f^-1 B_f^T, D_f the lumped M_f (its
        diagonal times :func:`lumping_factor`)."""
        for form, matrix in zip(self.darcy_forms, (self.darcy_full, self.water_mass)):
            assemble_into(form, matrix)
        self.water_mass.getDiagonal(self.diagonal)
        diagonal = self.diagonal.array_r[self.water_rows]
        inverse = np.zeros_like(diagonal)
        positive = diagonal > 0  # Dirichlet and constrained rows: their B_f column is zero anyway
        inverse[positive] = 1.0 / (self.lumping * diagonal[positive])
        product = self._darcy_operator(inverse)
        self.screened.zeroEntries()
        for part in (self.screened_mass, product):
            self.screened.axpy(1.0, part, structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        product.destroy()

    def _assemble_viscous(self) -> None:
        """The Schur's viscous part w M_L^-1 (M_L the row-sum lumped mass) on the mu split's rows,
        zero on constrained and Dirichlet rows (there the Laplacian part's identity acts alone)."""
        problem = self.problem
        lumped = dolfinx_mpc.assemble_vector(self.viscous_form, problem.mpc)
        lumped.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        rows = self.local_rows["mu"]
        weights = lumped.array_r[rows]
        lumped.destroy()
        inverse = np.zeros_like(weights)
        free = (weights > 0) & self.viscous_rows
        inverse[free] = 1.0 / weights[free]
        self.viscous.array[:] = inverse

    def configure(self, pc: PETSc.PC, prefix: str, user_set) -> None:
        """Define the splits on ``pc`` (type fieldsplit) and the Schur sum on the mu split
        unless the options database names another PC for it (``user_set(key)``)."""
        for split in self.splits:
            pc.setFieldSplitIS((split, self.index_sets[split]))
        subs = dict(zip(self.splits, pc.getFieldSplitSubKSP()))
        self.split_solvers = subs
        if self.doubly and not user_set(prefix + "fieldsplit_mu_pc_type"):
            sub = subs["mu"].getPC()
            sub.setType("python")
            sub.setPythonContext(SchurSum(self.screened, prefix + "fieldsplit_mu_", self, self.viscous))
        if not user_set(prefix + "fieldsplit_velocity_pc_type"):
            sub = subs["velocity"].getPC()
            sub.setType("python")
            row_order, column_map = self._nodal_velocity_order(self.problem)
            transform = PETSc.Options().getBool(prefix + "fieldsplit_velocity_friction_transform", False)
            nodal = NodalVelocity(row_order, column_map, 2 * self.problem.model.dim,
                                  prefix + "fieldsplit_velocity_nodal_", self.problem.comm, self,
                                  friction_transform=transform)
            if PETSc.Options().getBool(prefix + "fieldsplit_velocity_translations", not self._velocity_anchored()):
                nodal = TranslationCorrection(nodal, self._translation_positions(), self.problem.comm)
            if self.transform is not None:
                positions = np.searchsorted(self.local_rows["velocity"], self.problem.owned_dofs(("u_s",)))
                nodal = TransportedLabelVelocity(nodal, self.transform, positions,
                                                 prefix + "fieldsplit_velocity_mass_", self)
            sub.setPythonContext(nodal)

    def _velocity_anchored(self) -> bool:
        """Whether a Dirichlet condition holds a velocity dof anywhere (the walled box, the
        sneeze): then no translation of the phases is left to their inertia alone."""
        local = bool(np.isin(dirichlet_dofs(self.problem.bcs), self.local_rows["velocity"]).any())
        return self.problem.comm.allreduce(local, op=MPI.LOR)

    def _translation_positions(self) -> list[np.ndarray]:
        """Local positions, in the velocity split, of the owned dofs of each component of u_f
        and of u_s, without the constrained (periodic images) and Dirichlet ones, whose rows
        of P are the identity's."""
        problem = self.problem
        owned = problem.mixed_space.dofmap.index_map.size_local * problem.mixed_space.dofmap.index_map_bs
        fixed = np.concatenate([np.asarray(problem.mpc.slaves), dirichlet_dofs(problem.bcs)])
        columns = []
        for field in ("u_f", "u_s"):
            space, dofs = problem.collapsed[field]
            nodal = np.asarray(dofs).reshape(-1, space.dofmap.index_map_bs)
            for component in nodal.T:
                free = component[(component < owned) & ~np.isin(component, fixed)]
                columns.append(np.searchsorted(self.local_rows["velocity"], np.sort(free)))
        return columns

    def check_splits(self) -> None:
        """Raise :class:`InnerSolveError` if a split's own solve failed. (PETSc lets a split
        that stops at its iteration limit pass; an iterative split configured by the user
        must reach its tolerance.)"""
        for ksp in self.split_solvers.values():
            _check_inner(ksp, self)

    def _nodal_velocity_order(self, problem):
        """(row_order, column_map) of :class:`NodalVelocity`: u_f and u_s nodes paired by coordinates."""
        owned = problem.mixed_space.dofmap.index_map.size_local * problem.mixed_space.dofmap.index_map_bs
        split_rows = self.local_rows["velocity"]
        nodes = []
        for field in ("u_f", "u_s"):
            space, dofs = problem.collapsed[field]
            bs = space.dofmap.index_map_bs
            count = space.dofmap.index_map.size_local
            coordinates = np.round(space.tabulate_dof_coordinates()[:count], 10)
            order = np.lexsort(coordinates.T[::-1])
            nodes.append(np.asarray(dofs).reshape(-1, bs)[:count][order])
        rows = np.hstack(nodes).ravel()  # W local indices, node by node
        if rows.size != split_rows.size or (rows >= owned).any():
            raise RuntimeError("velocity nodes of u_f and u_s do not pair up")
        row_order = np.searchsorted(split_rows, rows)
        new_of_old = np.empty_like(row_order)
        new_of_old[row_order] = np.arange(row_order.size)
        comm = problem.comm
        sizes = comm.allgather(row_order.size)
        offset = sum(sizes[:comm.rank])
        column_map = np.concatenate(comm.allgather(new_of_old + offset))
        return row_order.astype(np.int64), column_map.astype(np.int64)

