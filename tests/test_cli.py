"""Configuration loading, the CLI and the shared 1D output files."""

import subprocess
import sys

import numpy as np
import pytest

from porodolfinx.cli import main
from porodolfinx.config import Config, ConfigError, load_config
from porodolfinx.io import read_timeseries

from helpers import assert_refused, clean_env, write_shared

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

SMALL_RUN = """
[model]
kind = "doubly_incompressible"
[domain]
cells = 32
[time]
t_end = 1.0
[output]
interval = 0.25
"""

# (TOML text, words the one-line message must contain)
BAD_CONFIGS = {
    "g0 above 1": ("[model]\ng0 = 1.5", ["[model] g0", "1.5", "0 < g0 < 1"]),
    "g0 zero": ("[model]\ng0 = 0", ["[model] g0", "0 < g0 < 1"]),
    "g0 negative": ("[model]\ng0 = -0.2", ["[model] g0", "-0.2"]),
    "negative K": ("[model]\nK = -1.0", ["[model] K", "-1.0", ">= 0"]),
    "zero rho_f": ("[model]\nrho_f = 0.0", ["[model] rho_f", "> 0"]),
    "negative rho_s0": ("[model]\nrho_s0 = -3", ["[model] rho_s0", "> 0"]),
    "zero alpha": ("[model]\nalpha = 0", ["[model] alpha", "> 0"]),
    "non-positive L": ("[domain]\nL = 0", ["[domain] L", "> 0"]),
    "negative L": ("[domain]\nL = -5.0", ["[domain] L", "-5.0"]),
    "non-positive t_end": ("[time]\nt_end = 0.0", ["[time] t_end", "> 0"]),
    "t_end below dt": ("[time]\nt_end = 0.001\ndt = 0.01", ["[time] t_end", ">= dt"]),
    "non-positive dt": ("[time]\ndt = -0.1", ["[time] dt", "> 0"]),
    "unknown time scheme": ('[time]\nscheme = "bdf3"', ["[time] scheme", "'bdf3'", "'midpoint', 'bdf2'"]),
    "too few cells": ("[domain]\ncells = 4", ["[domain] cells", ">= 8"]),
    "unknown key": ("[model]\nalpah = 1.0", ["[model] alpah", "unknown key", "did you mean 'alpha'"]),
    "unknown section": ("[muscel]\nS0 = 1.0", ["[muscel]", "unknown section", "did you mean 'muscle'"]),
    "unknown muscle kind": ('[muscle]\nkind = "travleling"', ["[muscle] kind", "'travleling'",
                                                            "did you mean 'travelling'"]),
    "unknown model kind": ('[model]\nkind = "elastic"', ["[model] kind", "compressible_matrix"]),
    "wrong type": ('[model]\nK = "large"', ["[model] K", "'large'", "must be a number"]),
    "bool for a number": ("[domain]\ncells = true", ["[domain] cells", "integer"]),
    "float cells": ("[domain]\ncells = 64.5", ["[domain] cells", "integer"]),
    "output interval": ("[output]\ninterval = 0", ["[output] interval", "> 0"]),
    "unknown integrator": ('[reduced]\nintegrator = "euler"', ["[reduced] integrator", "LSODA"]),
    "not TOML": ("[model\nK = 1", ["not valid TOML"]),
}


def test_defaults_are_the_papers_pulse_case():
    cfg = Config()
    assert (cfg.model.g0, cfg.model.K, cfg.model.alpha, cfg.model.beta) == (0.5, 1.0, 1.0, 1.0)
    assert (cfg.muscle.kind, cfg.muscle.S0, cfg.muscle.W, cfg.muscle.T) == ("pulse", 0.1, 1.0, 1.0)


@pytest.mark.parametrize("name", BAD_CONFIGS)
def test_bad_config_is_refused_with_a_clear_message(name, shared_tmp_path, comm, capsys):
    text, words = BAD_CONFIGS[name]
    path = shared_tmp_path / "bad.toml"
    write_shared(comm, path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    for word in words:
        assert word in str(err.value)
    outdir = shared_tmp_path / "out"
    assert_refused([["reduced1d", path, "--output", outdir, "--quiet"], ["validate", path]], words, comm, capsys,
                   outdir)


def test_missing_config_file(capsys, comm):
    assert main(["validate", "/nonexistent/run.toml"]) == 2
    if comm.rank == 0:
        assert "does not exist" in capsys.readouterr().err




def test_cli_process_exit_status_and_no_traceback(tmp_path):
    """The real console process: bad input exits 2 with one line and no traceback."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[model]\nK = -1.0\n")
    proc = subprocess.run([sys.executable, "-m", "porodolfinx", "reduced1d", str(bad), "--output",
                           str(tmp_path / "out")], capture_output=True, text=True, env=clean_env(), cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "porodolfinx: error: [model] K = -1.0: must be >= 0"
    assert not (tmp_path / "out").exists()
    help_proc = subprocess.run([sys.executable, "-m", "porodolfinx", "--help"], capture_output=True, text=True,
                               env=clean_env())
    assert help_proc.returncode == 0 and "reduced1d" in help_proc.stdout


def test_reduced1d_writes_the_shared_1d_outputs(shared_tmp_path, comm):
    cfg_path = shared_tmp_path / "run.toml"
    write_shared(comm, cfg_path, SMALL_RUN)
    outdir = shared_tmp_path / "out"
    assert main(["reduced1d", str(cfg_path), "--output", str(outdir), "--quiet"]) == 0
    comm.Barrier()
    profiles = np.load(outdir / "profiles.npz")
    assert np.all(np.diff(profiles["x"]) > 0) and profiles["x"].size == 32
    assert np.allclose(profiles["t"], [0, 0.25, 0.5, 0.75, 1.0])
    assert profiles["xi"].shape == profiles["phi"].shape == (5, 32)
    series = read_timeseries(outdir / "timeseries.csv")
    for column in ("t", "M_s", "M_f", "M", "E", "dissipation", "muscle_power", "D_mean", "D_spread"):
        assert column in series
    assert np.allclose(series["t"], profiles["t"])
    # the resolved config has every default filled in and reproduces the run's config
    resolved = load_config(outdir / "config.toml")
    assert resolved == load_config(cfg_path)
    assert "beta = 1.0" in (outdir / "config.toml").read_text()
    for png in ("space_time.png", "momenta.png", "D.png"):
        assert (outdir / png).stat().st_size > 1000
    assert not list(outdir.glob(".*"))  # no temporary files left behind


def test_sneeze_3d_defaults_to_the_block_solver_unless_a_solver_is_named():
    """``sneeze --dim 3`` runs the block solver with exact Newton (a fresh preconditioner)
    (MUMPS needs minutes per 3D factorisation); a file that names ``linear_solver`` keeps
    the defaults of its solver, and its other [solver] keys stay its own. Bug it catches:
    the 3D solver defaults forced onto a run that chose MUMPS (exact Newton with LU); the 3D
    geometry defaults replacing the dimension or a file's own [sponge] keys."""
    from porodolfinx.sneeze_config import SneezeConfig, sneeze_overrides

    chosen = SneezeConfig().replace(**sneeze_overrides(3, {}))
    assert (chosen.sponge.dim, chosen.solver.linear_solver) == (3, "block")
    assert chosen.sponge.mirror and chosen.sponge.copies == 4  # the quarter model
    assert not chosen.solver.reuse_preconditioner and not chosen.solver.reuse_jacobian
    mumps = SneezeConfig().replace(**sneeze_overrides(3, {"solver": {"linear_solver": "mumps"}}))
    assert mumps.solver == SneezeConfig().solver  # the sneeze's MUMPS defaults (kept Jacobian)
    partial = sneeze_overrides(3, {"solver": {"reuse_jacobian": True}, "mesh": {"size_factor": 4.0}})
    assert partial["solver"] == {"linear_solver": "block", "atol": 1e-11} and "mesh" not in partial
    whole = SneezeConfig().replace(**sneeze_overrides(3, {"sponge": {"mirror": False}}))
    assert whole.sponge.dim == 3 and not whole.sponge.mirror  # a file's own geometry key wins
    assert sneeze_overrides(2, {}) == {"sponge": {"dim": 2}} and sneeze_overrides(None, {}) == {}


def test_validate_checks_the_file_for_the_subcommand_it_names(shared_tmp_path, comm, capsys):
    """``validate --for sneeze`` checks a sneeze file as ``sneeze`` would (naming the bad value);
    without it the file is checked as a ``run`` file, and a sneeze section then says which
    subcommand it belongs to. Bug it catches: validate guessing the kind from the file's tables
    (a sneeze file holding only ``[pump]`` was checked as a run file and refused for its section)."""
    path = shared_tmp_path / "pump.toml"
    write_shared(comm, path, "[pump]\nspeed = -5.0\n")
    assert_refused([["validate", path, "--for", "sneeze"], ["sneeze", path, "--output", shared_tmp_path / "o"]],
                   ["[pump] speed", "-5.0", "> 0"], comm, capsys, shared_tmp_path / "o")
    lines = assert_refused([["validate", path]], ["[pump]: unknown section", "--for sneeze"], comm, capsys)
    if comm.rank == 0:
        assert len(lines) == 1
    good = shared_tmp_path / "good.toml"
    write_shared(comm, good, "[pump]\nspeed = 5.0\n")
    assert main(["validate", str(good), "--for", "sneeze"]) == 0
    if comm.rank == 0:
        assert "valid sneeze configuration (2D" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["run"], ["reduced1d"], ["sneeze"], ["sneeze", "--dim", "3"],
                                  ["validate", "--for", "sneeze", "--dim", "3"]])
def test_print_config_prints_the_resolved_configuration_and_runs_nothing(argv, shared_tmp_path, comm, capsys):
    """``--print-config`` prints every key of the configuration the subcommand would run (TOML that
    loads back to the same configuration) and exits 0 without writing anything. With ``--dim 3``
    the printed configuration is the 3D preset's (a quarter model, the block solver). Bug it
    catches: the preset or a default missing from the printed file (it would not reload equal)."""
    from porodolfinx.config import Config
    from porodolfinx.sneeze_config import SneezeConfig, load_sneeze_config

    out = shared_tmp_path / "out"
    extra = [] if argv[0] == "validate" else ["--output", str(out)]
    assert main(argv[:1] + [*argv[1:], "--print-config"] + extra) == 0
    text = capsys.readouterr().out
    assert not out.exists()
    printed = shared_tmp_path / "printed.toml"
    write_shared(comm, printed, comm.bcast(text, root=0))
    if "sneeze" in argv:
        dim = 3 if "3" in argv else None
        cfg = load_sneeze_config(printed)
        assert cfg == load_sneeze_config(None, dim=dim) and (cfg != SneezeConfig()) == (dim == 3)
        assert (cfg.sponge.dim, cfg.sponge.mirror, cfg.solver.linear_solver) == (
            (3, True, "block") if dim == 3 else (2, False, "mumps"))
    else:
        assert load_config(printed) == Config()


def test_the_3d_preset_is_validated_like_a_user_file(monkeypatch, tmp_path):
    """The 3D defaults are a TOML file checked as any sneeze file: a bad value in it is refused with
    the preset's path, the key and the value. Bug it catches: presets applied unvalidated."""
    import porodolfinx.sneeze_config as sneeze_config

    assert sneeze_config.preset_3d()["solver"]["linear_solver"] == "block"
    broken = tmp_path / "sneeze_3d.toml"
    broken.write_text(sneeze_config.PRESET_3D.read_text().replace("dt = 60.0", "dt = -60.0"))
    monkeypatch.setattr(sneeze_config, "PRESET_3D", broken)
    with pytest.raises(ConfigError, match=r"sneeze_3d.toml: \[time\] dt = -60.0: must be > 0"):
        sneeze_config.preset_3d()
