"""Checkpoints: everything needed to continue a run exactly, written so that none is ever
half-written.

Layout of ``DIR/checkpoint/``: ``state_<step>.npz`` (rank 0: every dof of the state with
its field, component and coordinates), ``driver_<step>.npz`` (rank 0: the outputs so far)
and ``meta.json`` (rank 0, written last): the state layout version, the step it belongs
to, t, dt, the number of ranks, the global size, the resolved configuration and the
driver's own record (rows of the time series, step-integral totals, counters). Every file
is written under a temporary name and renamed; meta.json is renamed only after the state, and older steps'
files are removed after that, so a checkpoint is always complete. The implicit midpoint
rule is a one-step scheme: the state at t_n is all it needs; BDF2 also needs the state at
t_{n-1} and the step between them (``history`` and ``history_dt`` in the state file, the
stepper's :attr:`porodolfinx.timestepping.TimeStepper.history`; history_dt = 0: none).

Dofs are matched by (field, component, coordinates), not by their local numbers: the mesh
partition of a gmsh mesh is not reproducible from run to run. The restart must use the
same number of ranks (as documented for users; the matching itself would not need it).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .config import ConfigError
from .io import atomic_path
from .layout import LAYOUT as MIXED_LAYOUT

SUBDIR = "checkpoint"
META = "meta.json"
# the version of what a checkpoint holds; a checkpoint of another version is refused
# (3: the profiles hold the pore pressure; 4: the state holds a multistep scheme's history)
LAYOUT = 4
META_KEYS = ("layout", "step", "t", "dt", "ranks", "global_size", "config", "driver")
STATE_KEYS = ("keys", "coords", "values", "history", "history_dt")


class CheckpointError(ConfigError):
    """A checkpoint is missing, incomplete or does not fit the run."""


def _write_npz(path: Path, **arrays) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)


def match_dofs(saved_keys: np.ndarray, saved_coords: np.ndarray, keys: np.ndarray,
               coords: np.ndarray) -> np.ndarray:
    """For each dof (key, coordinates), the index of the saved dof with the same key at the
    same place, or -1 where there is none.

    "The same place" is nearest within a tolerance of 1e-9 of the mesh's extent, far below the
    distance between two dofs of one key and far above the round-off (1e-16 relative) by which
    the coordinates tabulated on another partition differ. Rounding the coordinates to a grid
    instead fails for a coordinate at a half grid step: a gmsh node at z = 0.3283203125 mm
    (a binary fraction) rounds up on one partition and down on the other.
    """
    from scipy.spatial import cKDTree

    extent = float(np.abs(saved_coords).max()) if saved_coords.size else 0.0
    extent = extent if extent > 0.0 else 1.0
    tolerance = 1e-9 * extent

    def points(k, x):  # the key as an extra coordinate, keys 2 extents apart: never confused
        return np.column_stack([k.astype(float) * 2.0 * extent, x])

    if not len(keys):
        return np.zeros(0, dtype=np.int64)
    distance, where = cKDTree(points(saved_keys, saved_coords)).query(points(keys, coords),
                                                                       distance_upper_bound=tolerance)
    return np.where(np.isfinite(distance), where, -1).astype(np.int64)


def write_checkpoint(outdir, stepper, config_text: str, driver_arrays: dict, driver_scalars: dict) -> Path:
    """Collective; reads of ``stepper`` its ``comm`` and ``state_record()``. ``driver_arrays``
    (rank 0's numpy outputs) and ``driver_scalars`` (JSON-able)."""
    comm = stepper.comm
    directory = Path(outdir) / SUBDIR
    record = stepper.state_record()
    step = record["step"]
    gathered = comm.gather(tuple(record[key] for key in ("keys", "coords", "values", "history")), root=0)
    if comm.rank == 0:
        directory.mkdir(parents=True, exist_ok=True)
        keys, coords, values, history = (np.concatenate(part) for part in zip(*gathered))
        state, driver = _files(directory, step)
        _write_npz(state, keys=keys, coords=coords, values=values, history=history, history_dt=record["history_dt"],
                   t=record["t"], step=step)
        _write_npz(driver, **driver_arrays)
        meta = dict(layout=LAYOUT, fields=list(MIXED_LAYOUT.names), step=step, t=record["t"], dt=record["dt"],
                    ranks=comm.size, global_size=record["global_size"], config=config_text, driver=driver_scalars)
        with atomic_path(directory / META) as tmp:
            tmp.write_text(json.dumps(meta, indent=1))
        for old in directory.glob("*.npz"):
            if old not in (state, driver):
                old.unlink()
    comm.Barrier()
    return directory


def _files(directory: Path, step) -> tuple[Path, Path]:
    return directory / f"state_{step}.npz", directory / f"driver_{step}.npz"


def _check_complete(restart, directory: Path, meta) -> str | None:
    """Why the checkpoint in ``directory`` cannot be continued from (None if it can): another
    layout, a missing or damaged file."""
    where = f"--restart {restart}"
    if not isinstance(meta, dict) or meta.get("layout") != LAYOUT:
        layout = meta.get("layout", "none") if isinstance(meta, dict) else "none"
        return (f"{where}: the checkpoint has state layout {layout}; this version of porodolfinx reads layout "
                f"{LAYOUT} (continue it with the version that wrote it, or start afresh)")
    if meta.get("fields", list(MIXED_LAYOUT.names)) != list(MIXED_LAYOUT.names):
        return (f"{where}: the checkpoint holds the fields {', '.join(map(str, meta['fields']))}; this version of "
                f"porodolfinx has {', '.join(MIXED_LAYOUT.names)} (continue it with the version that wrote it, "
                "or start afresh)")
    missing = [key for key in META_KEYS if key not in meta]
    if missing:
        return f"{where}: {directory / META} lacks {', '.join(missing)}; the checkpoint is damaged"
    state, driver = _files(directory, meta["step"])
    for path, keys in ((state, STATE_KEYS), (driver, ())):
        if not path.is_file():
            return f"{where}: the checkpoint is partial: {path} is missing"
        try:
            with np.load(path) as data:
                absent = [key for key in keys if key not in data.files]
                for key in data.files:  # read every array: a truncated file fails here
                    data[key]
        except Exception as err:  # zipfile, numpy and OS errors of a damaged file
            return f"{where}: {path} is damaged ({type(err).__name__}: {err})"
        if absent:
            return f"{where}: {path} lacks {', '.join(absent)}; the checkpoint is damaged"
    return None


def read_meta(outdir, comm) -> dict:
    """The checkpoint's meta data (collective), after checking that the checkpoint is complete
    and of this layout; or a :class:`CheckpointError`."""
    meta, error = None, None
    if comm.rank == 0:
        directory = Path(outdir) / SUBDIR
        path = directory / META
        try:
            meta = json.loads(path.read_text())
        except FileNotFoundError:
            error = f"--restart {outdir}: no checkpoint there ({path} does not exist)"
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            error = f"--restart {outdir}: {path} is not valid JSON ({err}); the checkpoint is damaged"
        else:
            error = _check_complete(outdir, directory, meta)
    meta, error = comm.bcast((meta, error), root=0)
    if error:
        raise CheckpointError(error)
    if meta["ranks"] != comm.size:
        raise CheckpointError(f"--restart {outdir}: the checkpoint was written on {meta['ranks']} rank(s); "
                              f"restart with mpirun -n {meta['ranks']} (this run has {comm.size})")
    return meta


def check_same_config(meta: dict, config_text: str, restart, may_differ: tuple = ()) -> None:
    """A restart continues the same run: the resolved configuration (TOML text) must equal the
    checkpoint's, compared as TOML values (tuples are arrays there), except the (section, key)
    pairs in ``may_differ``."""
    import tomllib

    saved = tomllib.loads(meta["config"])
    current = tomllib.loads(config_text)
    for section in sorted(set(saved) | set(current)):
        for key in sorted(set(saved.get(section, {})) | set(current.get(section, {}))):
            if (section, key) in may_differ:
                continue
            then, now = saved.get(section, {}).get(key), current.get(section, {}).get(key)
            if now != then:
                allowed = ", ".join(f"[{s}] {k}" for s, k in may_differ) or "nothing"
                raise CheckpointError(f"--restart {restart}: [{section}] {key} = {now!r} differs from the "
                                      f"checkpoint's {then!r}; only {allowed} may change")


def restore_checkpoint(outdir, stepper, meta: dict) -> dict:
    """Load the state into ``stepper`` (its ``comm``, ``global_size``, ``dof_keys()`` and
    ``load_state()``); returns rank 0's driver arrays (empty elsewhere)."""
    comm = stepper.comm
    directory = Path(outdir) / SUBDIR
    if stepper.global_size != meta["global_size"]:
        raise CheckpointError(f"--restart {outdir}: the checkpoint has {meta['global_size']} unknowns, this "
                              f"configuration {stepper.global_size}")
    saved = None
    if comm.rank == 0:
        with np.load(_files(directory, meta["step"])[0]) as data:
            saved = (data["keys"], data["coords"], data["values"], data["history"], float(data["history_dt"]))
    saved_keys, saved_coords, saved_values, saved_history, history_dt = comm.bcast(saved, root=0)
    _, keys, coords = stepper.dof_keys()
    where = match_dofs(saved_keys, saved_coords, keys, coords)
    unmatched = comm.allreduce(int(np.count_nonzero(where < 0)))
    if unmatched:
        raise CheckpointError(f"--restart {outdir}: the checkpoint's dofs do not match this mesh ({unmatched} of "
                              f"{meta['global_size']} dofs have none at their place)")
    stepper.load_state(saved_values[where], saved_history[where], history_dt, float(meta["t"]), int(meta["step"]),
                       float(meta["dt"]))
    arrays = {}
    if comm.rank == 0:
        with np.load(_files(directory, meta["step"])[1]) as data:
            arrays = {key: data[key] for key in data.files}
    return arrays


STOP_SIGNALS = ("SIGINT", "SIGTERM", "SIGUSR1")  # what a StopRequest catches


class StopRequest:
    """SIGINT, SIGTERM or SIGUSR1 set a flag; the run abandons the step in progress (at its next
    Newton or fifth Krylov iteration, :meth:`porodolfinx.timestepping.TimeStepper.set_interrupt`),
    writes the checkpoint of the last completed step, says so and exits.

    Through ``mpirun`` (Open MPI 4.1) only SIGUSR1 (and SIGUSR2) reach the ranks as a plain signal:
    on SIGTERM or SIGINT mpirun kills its ranks within about a second (measured 0.4-0.8 s here),
    whatever the rank is doing. So stop a run under mpirun with ``kill -USR1 <mpirun's pid>`` (a batch
    scheduler: Slurm's ``--signal=USR1@300``); a SIGTERM to mpirun (``timeout``, a scheduler's
    time limit) loses what came after the last checkpoint, which ``[output] checkpoint_minutes``
    (10 by default) bounds. Run directly (one rank, no mpirun), SIGINT and SIGTERM are honoured too."""

    def __init__(self):
        self.signal = None
        self._previous = {}

    @property
    def name(self) -> str:
        import signal

        return signal.Signals(self.signal).name if self.signal is not None else "a stop request"

    def __enter__(self):
        import signal

        for name in STOP_SIGNALS:
            sig = getattr(signal, name)
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signal = signum

    def requested(self, comm) -> bool:
        """Collective: did any rank receive a signal? Every rank then holds it (a signal may reach
        one rank only), so that all say the same."""
        from mpi4py import MPI

        agreed = comm.allreduce(int(self.signal or 0), op=MPI.MAX)
        if agreed and self.signal is None:
            self.signal = agreed
        return bool(agreed)

    def __exit__(self, *exc):
        import signal

        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False
