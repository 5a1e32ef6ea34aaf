"""Faults at the driver's edges, each made by damaging a real file: a restart checkpoint that is
partial, truncated or of another state layout, a [mesh] file that is not a gmsh mesh or is cut
short, an output directory that cannot be written. Each is refused with one clear line (exit
2), and nothing already in the output directory is overwritten."""

import hashlib
import json

import pytest

from porodolfinx.checkpoint import LAYOUT
from porodolfinx.cli import main

from helpers import assert_refused, write_shared

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

RUN = """
[model]
kind = "doubly_incompressible"
[domain]
cells = 16
[time]
t_end = 0.4
dt = 0.1
[output]
interval = 0.2
checkpoint_every = 2
"""


def _contents(directory) -> dict:
    """Every file below ``directory`` with a hash of its bytes."""
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _refused(argv, words, comm, capsys):
    """``argv`` exits 2 with one error line on rank 0 holding every one of ``words``."""
    assert_refused([argv], words, comm, capsys)


@pytest.fixture
def finished_run(shared_tmp_path, comm):
    """A completed run with its checkpoint (of the last step) in OUT."""
    config = shared_tmp_path / "run.toml"
    write_shared(comm, config, RUN)
    out = shared_tmp_path / "out"
    assert main(["run", str(config), "--output", str(out), "--quiet"]) == 0
    comm.Barrier()
    return config, out


def _damage(comm, action):
    if comm.rank == 0:
        action()
    comm.Barrier()


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _other_layout(meta_path):
    meta = json.loads(meta_path.read_text())
    meta["layout"] = LAYOUT - 1
    meta_path.write_text(json.dumps(meta))


DAMAGE = {  # what is done to OUT/checkpoint, and the words of the refusal
    "state file missing (partial)": (lambda c: (c / "state_4.npz").unlink(), ["partial", "state_4.npz is missing"]),
    "driver file missing (partial)": (lambda c: (c / "driver_4.npz").unlink(), ["partial", "driver_4.npz is missing"]),
    "state file truncated": (lambda c: _truncate(c / "state_4.npz"), ["state_4.npz is damaged"]),
    "meta.json truncated": (lambda c: _truncate(c / "meta.json"), ["meta.json is not valid JSON", "damaged"]),
    "another state layout": (lambda c: _other_layout(c / "meta.json"),
                             [f"state layout {LAYOUT - 1}", f"reads layout {LAYOUT}"]),
}


@pytest.mark.parametrize("case", DAMAGE)
def test_damaged_checkpoint_is_refused_and_nothing_overwritten(case, finished_run, comm, capsys):
    """A restart from a damaged checkpoint. Guards the driver's order: the checkpoint is checked
    before config.toml is rewritten or the mesh is built (a check after set-up, or none, lets the
    restart overwrite the outputs or die with a numpy traceback)."""
    config, out = finished_run
    damage, words = DAMAGE[case]
    _damage(comm, lambda: damage(out / "checkpoint"))
    before = _contents(out) if comm.rank == 0 else None
    _refused(["run", str(config), "--output", str(out), "--restart", str(out), "--quiet"],
             [f"--restart {out}"] + words, comm, capsys)
    comm.Barrier()
    if comm.rank == 0:
        assert _contents(out) == before


@pytest.fixture(scope="module")
def sponge_msh(tmp_path_factory):
    """A real coarse 2D sponge mesh written by the gmsh builder."""
    from mpi4py import MPI

    from geometry.sponge import SpongeGeometry, build_sponge_mesh

    comm = MPI.COMM_WORLD
    path = comm.bcast(tmp_path_factory.mktemp("msh") / "sponge.msh" if comm.rank == 0 else None, root=0)
    build_sponge_mesh(SpongeGeometry(), comm, size_factor=3.0, msh_file=path, reuse=False)
    comm.Barrier()
    return path


MESH_DAMAGE = {  # how the .msh text is damaged, and the words of the refusal
    "not a gmsh file": (lambda text: "sponge, but not as gmsh knows it\n", ["gmsh cannot read it"]),
    "cut in the elements": (lambda text: text[: int(0.9 * len(text))], ["gmsh cannot read it",
                                                                       "Could not read elements"]),
    "cut in the nodes": (lambda text: text[: int(0.4 * len(text))], ["gmsh cannot read it"]),
    "cut after the nodes": (lambda text: text[: text.index("$EndNodes") + len("$EndNodes\n")],
                            ["has no 2D cells", "cut short"]),
}


@pytest.mark.parametrize("case", MESH_DAMAGE)
def test_damaged_mesh_file_is_refused(case, sponge_msh, shared_tmp_path, comm, capsys):
    """``[mesh] file`` damaged. A file cut after its nodes is read by gmsh without an error and
    carries every marker: without the cell-count check it would reach model_to_mesh and fail
    there (under MPI, rank 0 alone used to raise while rank 1 waited in the broadcast)."""
    damage, words = MESH_DAMAGE[case]
    broken = shared_tmp_path / "broken.msh"
    write_shared(comm, broken, damage(sponge_msh.read_text()))
    config = shared_tmp_path / "sneeze.toml"
    write_shared(comm, config, f'[mesh]\nfile = "{broken}"\n')
    out = shared_tmp_path / "out"
    _refused(["sneeze", str(config), "--output", str(out), "--quiet"], ["[mesh] file", str(broken)] + words,
             comm, capsys)
    assert not out.exists()


@pytest.mark.parametrize("command", ["run", "sneeze"])
def test_unwritable_output_directory_is_refused(command, shared_tmp_path, comm, capsys):
    """--output below a regular file (root ignores permission bits, so a read-only directory
    would not do): refused before the mesh is built."""
    blocker = shared_tmp_path / "a_file"
    write_shared(comm, blocker, "not a directory\n")
    out = blocker / "out"
    _refused([command, "--output", str(out), "--quiet"], [f"--output {out}", "cannot write there"], comm, capsys)
    if comm.rank == 0:
        assert blocker.read_text() == "not a directory\n"
