"""Every demo runs to completion at coarse settings (its own asserts check the physics).

The demo runs in this process, so under ``mpirun -n 2`` it runs on both ranks.
"""

import runpy
import sys

import pytest

from helpers import REPO

DEMOS = sorted((REPO / "demos").glob("*.py"))


def test_there_are_demos():
    assert DEMOS


@pytest.mark.parametrize("demo", DEMOS, ids=lambda p: p.stem)
def test_demo_runs(demo, shared_tmp_path, monkeypatch, comm):
    outdir = shared_tmp_path / demo.stem
    monkeypatch.setattr(sys, "argv", [str(demo), "--quick", "--output", str(outdir)])
    runpy.run_path(str(demo), run_name="__main__")
    comm.Barrier()
    assert any(outdir.rglob("*.png"))
