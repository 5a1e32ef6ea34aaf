"""Checkpoints: everything needed to continue a run exactly, written so that none is ever
half-written.

Layout of ``DIR/checkpoint/``: ``state_<step>_rank<r>.npz`` (each rank's local dof values
of the state, ghosts included), ``driver_<step>.npz`` (rank 0: the outputs so far) and
``meta.json`` (rank 0, written last): the step it belongs to, t, dt, the number of ranks,
the global size and the resolved configuration. Every file is written under a temporary
name and renamed; meta.json is renamed only after every rank has written its state, and
older steps' files are removed after that, so a checkpoint is always complete. The
implicit midpoint rule is a one-step scheme: the state at t_n is all it needs.

Reading requires the same number of ranks (the partition, and with it the local dof
order, is a function of the mesh and the number of ranks).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .config import ConfigError
from .io import atomic_path

SUBDIR = "checkpoint"
META = "meta.json"


class CheckpointError(ConfigError):
    """A checkpoint is missing, incomplete or does not fit the run."""


def _write_npz(path: Path, **arrays) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)


def write_checkpoint(outdir, stepper, config_text: str, driver_arrays: dict, driver_scalars: dict) -> Path:
    """Collective. ``driver_arrays`` (rank 0's numpy outputs) and ``driver_scalars`` (JSON-able)."""
    comm = stepper.comm
    directory = Path(outdir) / SUBDIR
    step = stepper.step_index
    if comm.rank == 0:
        directory.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    _write_npz(directory / f"state_{step}_rank{comm.rank}.npz", w=stepper.w.x.array, t=stepper.t, step=step)
    if comm.rank == 0:
        _write_npz(directory / f"driver_{step}.npz", **driver_arrays)
    comm.Barrier()
    if comm.rank == 0:
        meta = dict(step=step, t=stepper.t, dt=float(stepper.dt.value), ranks=comm.size,
                    global_size=stepper.w.vector.getSize(), config=config_text, driver=driver_scalars)
        with atomic_path(directory / META) as tmp:
            tmp.write_text(json.dumps(meta, indent=1))
        for old in directory.glob("*.npz"):
            if not old.name.startswith((f"state_{step}_", f"driver_{step}.")):
                old.unlink()
    comm.Barrier()
    return directory


def read_meta(outdir, comm) -> dict:
    """The checkpoint's meta data (collective), or a :class:`CheckpointError`."""
    meta, error = None, None
    if comm.rank == 0:
        path = Path(outdir) / SUBDIR / META
        try:
            meta = json.loads(path.read_text())
        except FileNotFoundError:
            error = f"--restart {outdir}: no checkpoint there ({path} does not exist)"
        except json.JSONDecodeError as err:
            error = f"--restart {outdir}: {path} is not valid JSON ({err})"
    meta, error = comm.bcast((meta, error), root=0)
    if error:
        raise CheckpointError(error)
    if meta["ranks"] != comm.size:
        raise CheckpointError(f"--restart {outdir}: the checkpoint was written on {meta['ranks']} rank(s); "
                              f"restart with mpirun -n {meta['ranks']} (this run has {comm.size})")
    return meta


def restore_checkpoint(outdir, stepper, meta: dict) -> dict:
    """Load the state into ``stepper``; returns rank 0's driver arrays (empty elsewhere)."""
    comm = stepper.comm
    directory = Path(outdir) / SUBDIR
    if stepper.w.vector.getSize() != meta["global_size"]:
        raise CheckpointError(f"--restart {outdir}: the checkpoint has {meta['global_size']} unknowns, this "
                              f"configuration {stepper.w.vector.getSize()}")
    path = directory / f"state_{meta['step']}_rank{comm.rank}.npz"
    with np.load(path) as data:
        if data["w"].shape != stepper.w.x.array.shape or int(data["step"]) != meta["step"]:
            raise CheckpointError(f"--restart {outdir}: {path.name} does not match meta.json")
        stepper.w.x.array[:] = data["w"]
    stepper.t, stepper.step_index = float(meta["t"]), int(meta["step"])
    stepper.set_dt(float(meta["dt"]))
    arrays = {}
    if comm.rank == 0:
        with np.load(directory / f"driver_{meta['step']}.npz") as data:
            arrays = {key: data[key] for key in data.files}
    return arrays


class StopRequest:
    """SIGINT/SIGTERM set a flag; the run finishes its step, writes a checkpoint and exits."""

    def __init__(self):
        self.signal = None
        self._previous = {}

    def __enter__(self):
        import signal

        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signal = signum

    def requested(self, comm) -> bool:
        """Collective: did any rank receive a signal?"""
        return bool(comm.allreduce(self.signal is not None))

    def __exit__(self, *exc):
        import signal

        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False
