"""porodolfinx: active porous media (an elastic, muscle-driven matrix in an incompressible fluid).

Implements the model of Farkhutdinov, Gay-Balmaz and Putkaradze, "Actively deforming
porous media in an incompressible fluid: a variational approach".
"""

__version__ = "0.1.0"


def _quiet_jit_build_log() -> None:
    """Drop the INFO lines setuptools logs to the root logger while FFCx compiles a form
    ("running build_ext", the gcc command lines): the user's terminal shows our output. Warnings
    and errors pass; PORODOLFINX_JIT_LOG=1 shows everything."""
    import logging
    import os

    if os.environ.get("PORODOLFINX_JIT_LOG") != "1":
        logging.getLogger().addFilter(lambda record: record.levelno >= logging.WARNING)


_quiet_jit_build_log()


def _deterministic_partitions() -> None:
    """PT-Scotch on one thread, so that a mesh on N ranks is split the same way in every run
    (porodolfinx/partition.py)."""
    from .partition import single_threaded_scotch

    single_threaded_scotch()


_deterministic_partitions()
