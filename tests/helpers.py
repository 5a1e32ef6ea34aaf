"""Helpers and shared cases of the tests (no test module imports another: what two test
files share lives here, fixtures in conftest.py)."""

import os
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ERROR_PREFIX = "porodolfinx: error: "


def observed_orders(sizes, errors):
    """log(e_i / e_{i+1}) / log(h_i / h_{i+1}) for consecutive refinements."""
    sizes, errors = np.asarray(sizes, float), np.asarray(errors, float)
    return np.log(errors[:-1] / errors[1:]) / np.log(sizes[:-1] / sizes[1:])


def write_shared(comm, path, text: str) -> None:
    """Write a file on rank 0 and wait until every rank can read it."""
    if comm.rank == 0:
        path.write_text(text)
    comm.Barrier()


def clean_env() -> dict[str, str]:
    """The environment for a separate CLI process: without mpirun's variables, repo on the path."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PRTE_"))}
    env.update(PYTHONPATH=str(REPO) + os.pathsep + env.get("PYTHONPATH", ""),
               OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return env


def cut_against_full(stepper, form, cut) -> tuple[float, float, float]:
    """(|full|, |full - cut|, nonzeros of full), Frobenius norms: ``form`` assembled into the cut
    matrix (the stepper's way) and into one on dolfinx_mpc's full pattern, at the stepper's state."""
    import dolfinx_mpc
    from petsc4py import PETSc

    stepper._assemble_matrix(form, cut)
    full = dolfinx_mpc.assemble_matrix(form, stepper.mpc, bcs=stepper.bcs)
    scale = full.norm(PETSc.NormType.FROBENIUS)
    full.axpy(-1.0, cut, structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
    return scale, full.norm(PETSc.NormType.FROBENIUS), full.getInfo()["nz_used"]


def assert_refused(commands, words, comm, capsys, outdir=None) -> list[str]:
    """The refused-input contract: each CLI call in ``commands`` (argv lists) exits 2 and prints
    one line to stderr, ``porodolfinx: error: ...``, naming every one of ``words`` (the key, the
    value, what is allowed); no traceback, and nothing is written to ``outdir``. Returns rank 0's
    error lines (collective: every rank runs the calls)."""
    from porodolfinx.cli import main

    for argv in commands:
        assert main([str(a) for a in argv]) == 2, argv
    lines = capsys.readouterr().err.strip().splitlines()
    if comm.rank == 0:
        assert len(lines) == len(commands), lines
        for line in lines:
            assert line.startswith(ERROR_PREFIX), line
            for word in words:
                assert word in line, (word, line)
    if outdir is not None:
        assert not Path(outdir).exists(), f"{outdir} was written"
    return lines


# -- cases shared by several test files ---------------------------------------------------
MODELS = ["compressible_matrix", "doubly_incompressible"]
# travelling muscle waves away from the resonance of each model (docs/formulation.md, section 3)
WAVES = {"compressible_matrix": dict(kind="travelling", S0=0.05, U=0.5),
         "doubly_incompressible": dict(kind="travelling", S0=0.1, U=1.0)}


def pulse_config():
    """The paper's pulse case, shortened to t = 2."""
    from porodolfinx.config import Config

    return Config().replace(time=dict(t_end=2.0), output=dict(interval=0.4))


def reduced_reference(cfg, cells=512):
    """The reduced 1D solver's fine solution of ``cfg``: the independent reference of the FEM."""
    from porodolfinx.reduced1d import solve_reduced

    return solve_reduced(cfg.replace(domain=dict(cells=cells), reduced=dict(rtol=1e-11, atol=1e-13)), progress=False)


def xi_error(sol, ref, comm):
    """Relative L2 error over all outputs (rank 0 holds the profiles; the result is broadcast)."""
    if comm.rank == 0:
        stride = ref.xi.shape[1] // sol.xi.shape[1]
        value = np.linalg.norm(sol.xi - ref.xi[:, ::stride]) / np.linalg.norm(ref.xi[:, ::stride])
    return comm.bcast(value if comm.rank == 0 else None, root=0)


def integrate(expr, msh):
    """int expr dx over the whole mesh, at quadrature degree 8."""
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    value = fem.assemble_scalar(fem.form(expr * ufl.dx(domain=msh, metadata={"quadrature_degree": 8})))
    return msh.comm.allreduce(value, op=MPI.SUM)


# the coarse sneeze: one cycle, its phases shortened (the wall's front at 8 um/s crosses the 2.1 mm
# tract in 265 s); the tight tissue (k = 1e-12 m^2: the pump holds 4 Pa against the closed osculum;
# the default 1.5e-12 inflates this coarse sponge by 0.5 % only, and 1e-12 on the default mesh does
# not get through the osculum's reopening)
ONE_CYCLE = dict(cycles=1, rest_s=40.0, osculum_contraction_s=40.0, inflation_s=100.0, canal_contraction_s=320.0,
                 recovery_s=160.0, wall_wave_speed=8.0)
SNEEZE_REFERENCE = REPO / "tests" / "data" / "sneeze_coarse.npz"  # regenerate: tests/data/regenerate.py
SNEEZE_PINNED = ("expelled_volume", "sponge_volume", "tissue_volume", "E", "water_left_tissue", "dermal_outflow")


def coarse_sneeze():
    """The coarse sneeze's configuration: the default axisymmetric (r, z) sponge at size factor 2 (677
    cells; at 3 its dermis leaks: 78.5 % of the contraction out through the osculum against 84.8 % at
    2 and 84.6 % at 1.5), dt 20 s, :data:`ONE_CYCLE`, pump off."""
    from porodolfinx.sneeze_config import SneezeConfig

    return SneezeConfig().replace(mesh=dict(size_factor=2.0), time=dict(dt=20.0), output=dict(interval=20.0),
                                  protocol=ONE_CYCLE, pump=dict(enabled=False), material=dict(permeability=1e-12))
