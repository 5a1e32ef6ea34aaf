"""Matrices on the couplings their forms have: sparsity patterns cut to component blocks.

A form on the mixed space inserts its whole element matrix (124 x 124 entries per P2/P1
tetrahedron), so the sparsity pattern dolfinx_mpc builds couples every component of every
field with every other. Most of those blocks stay zero: a label's transport couples each of
its components with itself and with one velocity, the friction couples u_f and u_s
component by component, and the momenta do not see the fluid label. On the periodic 3D box
53 % of the Jacobian's pattern are such blocks; stored, multiplied and copied by every field
split, they cost memory and time like the rest (benchmarks/results/cube_step.md).

* :func:`coupled_components` finds the component pairs a bilinear form couples by calling
  its compiled kernels on sample cells (and facets) with the state's coefficient values
  perturbed;
* :func:`constraint_closure` adds the pairs the multi-point constraints mix in (a slave's
  entries move to its masters);
* :class:`CutPattern` builds each matrix from the constrained pattern with only those
  blocks (and the diagonal).

An entry outside the blocks is still inserted (PETSc allocates it: dolfinx_mpc's assembler
ignores PETSc's error codes, so MAT_NEW_NONZERO_ALLOCATION_ERR would drop it silently), and
the stepper reports the grown pattern (``TimeStepper.pattern_growth``).
"""

from __future__ import annotations

import cffi
import dolfinx.cpp
import numpy as np
from dolfinx_mpc import cpp as mpc_cpp
from mpi4py import MPI
from petsc4py import PETSc

_ffi = cffi.FFI()
SAMPLE_CELLS = 12  # cells sampled per integral and rank, PERTURBATIONS draws of the state each
PERTURBATIONS = 3
PERTURBATION = 1e-2  # relative and absolute size of the draws
ROWS_PER_CHUNK = 5_000  # bounds the temporaries of the pattern cut
CELL_INTEGRAL, EXTERIOR_FACET_INTEGRAL, INTERIOR_FACET_INTEGRAL = 0, 1, 2  # ufcx_integral_type


def component_of_dof(W, collapsed, comm) -> np.ndarray:
    """The component of every global dof of the mixed space ``W`` (numbered field by field,
    a vector field's components in order), on every rank. ``collapsed``: W's collapsed
    sub-spaces with their dof maps in W's order, as ``W.sub(i).collapse()`` returns them."""
    if W.dofmap.index_map_bs != 1:
        raise ValueError(f"a mixed space has dof blocks of size 1, not {W.dofmap.index_map_bs}")
    owned_size = W.dofmap.index_map.size_local
    owned = np.full(owned_size, -1, dtype=np.int16)
    first = 0
    for space, dofs in collapsed:
        bs = space.dofmap.index_map_bs
        blocked = np.asarray(dofs).reshape(-1, bs)
        for component in range(bs):
            local = blocked[:, component]
            owned[local[local < owned_size]] = first + component
        first += bs
    if (owned < 0).any():
        raise RuntimeError("a dof of the mixed space belongs to none of its sub-spaces")
    return np.concatenate(comm.allgather(owned))


def _any_rank(flags: np.ndarray, comm) -> np.ndarray:
    """Element-wise logical or of ``flags`` over the ranks."""
    result = np.empty(flags.shape, dtype=np.uint8)
    comm.Allreduce(flags.astype(np.uint8), result, op=MPI.MAX)
    return result.astype(bool)


def _cell_values(function, cell: int) -> np.ndarray:
    """``function``'s dof values on ``cell`` in dolfinx's packing order (dof, then block component)."""
    dofmap = function.function_space.dofmap
    dofs = dofmap.cell_dofs(cell)
    return function.x.array[(dofs[:, None] * dofmap.bs + np.arange(dofmap.bs)).ravel()].astype(np.float64)


def _perturbed(values: np.ndarray, rng) -> np.ndarray:
    return values * (1 + PERTURBATION * rng.standard_normal(values.shape)) \
        + PERTURBATION * rng.standard_normal(values.shape)


def coupled_components(form, component: np.ndarray, comm, seed: int = 0) -> np.ndarray:
    """Booleans (i, j) over the components: the compiled bilinear ``form`` (both arguments on
    one space) couples test component i with trial component j on a sample cell or facet of
    some rank. ``component``: of every global dof (:func:`component_of_dof`). The kernels run
    at every coefficient and constant perturbed from its current value, so that a coupling
    that vanishes in this state (a velocity at rest, a muscle not yet active) still shows; a
    NaN entry counts as a coupling. A form with interior-facet integrals couples all."""
    count = int(component.max()) + 1
    coupled = np.zeros((count, count), dtype=bool)
    ufcx = form.ufcx_form
    if ufcx.num_integrals(INTERIOR_FACET_INTEGRAL) > 0:
        coupled[:] = True
        return coupled
    V = form.function_spaces[0]
    msh = V.mesh
    tdim = msh.topology.dim
    rng = np.random.default_rng(seed + comm.rank)
    to_global = V.dofmap.index_map.local_to_global
    geometry = msh.geometry
    cells = msh.topology.index_map(tdim).size_local
    constants = np.asarray(dolfinx.cpp.fem.pack_constants(form), dtype=np.float64)
    facets_per_cell = dolfinx.cpp.mesh.cell_num_entities(msh.topology.cell_type, tdim - 1)
    permutation = np.zeros(2, dtype=np.uint8)
    for kind in (CELL_INTEGRAL, EXTERIOR_FACET_INTEGRAL):
        integrals = ufcx.integrals(kind)
        for k in range(ufcx.num_integrals(kind)):
            kernel = integrals[k].tabulate_tensor_float64
            for cell in rng.choice(cells, size=min(SAMPLE_CELLS, cells), replace=False):
                cell = int(cell)
                values = [_cell_values(f, cell) for f in form.coefficients]
                element = component[to_global(V.dofmap.cell_dofs(cell))]
                coordinates = np.ascontiguousarray(geometry.x[geometry.dofmap.links(cell)], dtype=np.float64)
                for _ in range(PERTURBATIONS):
                    w = np.concatenate([_perturbed(v, rng) for v in values] + [np.empty(0)])
                    c = _perturbed(constants, rng)
                    facet = np.array([rng.integers(facets_per_cell)], dtype=np.intc)
                    A = np.zeros((element.size, element.size))
                    kernel(_ffi.cast("double *", A.ctypes.data), _ffi.cast("double *", w.ctypes.data),
                           _ffi.cast("double *", c.ctypes.data), _ffi.cast("double *", coordinates.ctypes.data),
                           _ffi.cast("int *", facet.ctypes.data), _ffi.cast("uint8_t *", permutation.ctypes.data))
                    rows, cols = np.nonzero(A != 0)  # NaN != 0 too
                    coupled[element[rows], element[cols]] = True
    return _any_rank(coupled, comm)


def constraint_closure(coupled: np.ndarray, mpc, component: np.ndarray, comm) -> np.ndarray:
    """``coupled`` with the component pairs the multi-point constraint ``mpc`` adds: its
    assembler moves a slave's row and column to the slave's masters, whose components may
    differ (a slip condition's)."""
    links = np.eye(coupled.shape[0], dtype=bool)  # links[a, b]: a slave of component a has a master of b
    slaves = np.asarray(mpc.slaves)
    if slaves.size:
        masters = mpc.masters  # node i: the masters of local dof i
        offsets = np.asarray(masters.offsets)
        counts = np.diff(offsets)[slaves]
        # the positions in masters.array of every slave's masters
        positions = np.repeat(offsets[slaves] - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
        to_global = mpc.function_space.dofmap.index_map.local_to_global
        slave_of_link = np.repeat(slaves, counts).astype(np.int32)
        links[component[to_global(slave_of_link)],
              component[to_global(np.asarray(masters.array)[positions])]] = True
    links = _any_rank(links, comm).astype(int)
    return (links.T @ coupled.astype(int) @ links) > 0


class CutPattern:
    """The sparsity pattern dolfinx_mpc builds for ``form`` on ``mpc``'s space, from which
    :meth:`matrix` makes AIJ matrices with the blocks of some component pairs only."""

    def __init__(self, form, mpc):
        pattern = mpc_cpp.mpc.create_sparsity_pattern(form, mpc._cpp_object, mpc._cpp_object)
        pattern.assemble()
        self.comm = mpc.function_space.mesh.comm
        rows_map, columns_map = pattern.index_map(0), pattern.column_index_map()
        self.owned = rows_map.size_local
        self.first = rows_map.local_range[0]
        self.size = rows_map.size_global
        graph = pattern.graph
        self.offsets = np.array(graph.offsets)  # copies: the pattern is freed below
        self.columns = np.array(graph.array)
        self.column_global = columns_map.local_to_global(
            np.arange(columns_map.size_local + columns_map.num_ghosts, dtype=np.int32))
        self.lgmap = PETSc.LGMap().create(self.column_global.astype(PETSc.IntType), comm=self.comm)
        del graph, pattern
        release_freed_memory()  # the builder's row lists, freed

    def matrix(self, coupled: np.ndarray, component: np.ndarray) -> PETSc.Mat:
        """A zero AIJ matrix on the pattern's entries (r, c) with ``coupled[component[r],
        component[c]]`` or r = c (Dirichlet and constrained rows keep their diagonal)."""
        indptr = np.zeros(self.owned + 1, dtype=PETSc.IntType)
        kept = []
        for start in range(0, self.owned, ROWS_PER_CHUNK):
            stop = min(start + ROWS_PER_CHUNK, self.owned)
            lengths = np.diff(self.offsets[start:stop + 1])
            rows = np.repeat(np.arange(start, stop) + self.first, lengths)
            columns = self.column_global[self.columns[self.offsets[start]:self.offsets[stop]]]
            keep = coupled[component[rows], component[columns]] | (rows == columns)
            kept.append(columns[keep].astype(PETSc.IntType))
            indptr[start + 1:stop + 1] = np.bincount(rows[keep] - self.first - start, minlength=stop - start)
        indptr = np.cumsum(indptr, dtype=PETSc.IntType)
        indices = np.concatenate(kept + [np.empty(0, dtype=PETSc.IntType)])
        sizes = ((self.owned, self.size), (self.owned, self.size))
        matrix = PETSc.Mat().createAIJ(sizes, csr=(indptr, indices, np.zeros(indices.size)), comm=self.comm)
        matrix.setLGMap(self.lgmap, self.lgmap)  # the assemblers insert with local (ghosted) indices
        matrix.setOption(PETSc.Mat.Option.IGNORE_ZERO_ENTRIES, True)
        matrix.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)  # see the module docstring
        return matrix


def release_freed_memory() -> None:
    """Return the C heap's free pages to the system (glibc's malloc_trim): the pattern
    builder's many small row lists, freed, would otherwise stay in the resident set."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        ctypes.CDLL(name).malloc_trim(0)
    except (OSError, AttributeError, TypeError):  # not glibc: nothing to do
        pass
