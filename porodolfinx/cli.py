"""Command line: ``porodolfinx <subcommand> [CONFIG.toml] --output DIR``.

Exit status: 0 on success, 1 when a solver stopped early (its outputs up to that
point are written), 2 on bad input (nothing is written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .config import ConfigError, load_config

EXIT_OK, EXIT_SOLVER_STOPPED, EXIT_BAD_INPUT = 0, 1, 2


def _error(message: str) -> int:
    from .parallel import is_root

    if is_root():
        print(f"porodolfinx: error: {message}", file=sys.stderr, flush=True)
    return EXIT_BAD_INPUT


SNEEZE_ONLY_SECTIONS = ("sponge", "material", "protocol", "mesh")
SNEEZE_BOUNDARY_KEYS = ("substrate", "bath_walls", "bath_top")  # [boundary] of a sneeze, not of a column


def _peek_toml(path) -> dict:
    """The file's tables if it is readable TOML, else {} (the config loader reports the error)."""
    import tomllib

    if path is None or not Path(path).is_file():
        return {}
    try:
        return tomllib.loads(Path(path).read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        return {}


def _is_sneeze_config(path) -> bool:
    tables = _peek_toml(path)
    boundary = tables.get("boundary", {})
    return any(section in tables for section in SNEEZE_ONLY_SECTIONS) or (
        isinstance(boundary, dict) and any(key in boundary for key in SNEEZE_BOUNDARY_KEYS))


def _cmd_validate(args) -> int:
    from .parallel import root_print

    if args.sneeze or _is_sneeze_config(args.config):
        from .sneeze_config import load_sneeze_config

        cfg = load_sneeze_config(args.config)
        root_print(f"{args.config or '(defaults)'}: valid sneeze configuration ({cfg.sponge.dim}D, "
                   f"t_end = {cfg.end_time:g} s, dt = {cfg.time.dt:g} s)")
        return EXIT_OK
    cfg = load_config(args.config)
    from .timestepping import step_counts

    step_counts(cfg)
    root_print(f"{args.config or '(defaults)'}: valid ({cfg.model.kind}, muscle {cfg.muscle.kind}, "
               f"{cfg.domain.cells} cells, t_end = {cfg.time.t_end})")
    return EXIT_OK


def _cmd_reduced1d(args) -> int:
    cfg = load_config(args.config)
    if not cfg.domain.periodic:
        raise ConfigError("[domain] periodic = false: the reduced 1D solver solves the periodic interval only; "
                          "run the column with 'porodolfinx run'")
    from .parallel import root_print, world

    comm = world()
    status = None
    if comm.rank == 0:  # the reduced solver is serial; other ranks wait
        from .output1d import write_1d_results
        from .reduced1d import solve_reduced

        solution = solve_reduced(cfg, progress=not args.quiet)
        files = write_1d_results(args.output, cfg, solution)
        status = (solution.completed, solution.message, [str(f) for f in files])
    completed, message, files = comm.bcast(status, root=0)
    root_print(f"reduced1d: {message}; wrote {', '.join(Path(f).name for f in files)} to {args.output}")
    return EXIT_OK if completed else EXIT_SOLVER_STOPPED


def _cmd_run(args) -> int:
    cfg = load_config(args.config)
    from .timestepping import step_counts

    step_counts(cfg)  # refuse a dt that does not divide t_end / the output interval before any mesh
    from .interval import solve_interval
    from .parallel import root_print, world

    from .checkpoint import StopRequest

    comm = world()
    with StopRequest() as stop:  # SIGINT/SIGTERM: finish the step, write a checkpoint, exit
        solution = solve_interval(cfg, comm, progress=not args.quiet, outdir=args.output,
                                  restart=args.restart, stop=stop)
    if comm.rank == 0:
        from .output1d import write_1d_results

        files = write_1d_results(args.output, cfg, solution)
        names = ", ".join(f.name for f in files)
    root_print(f"run: {solution.message}; wrote {names if comm.rank == 0 else ''} to {args.output}")
    comm.Barrier()
    return EXIT_OK if solution.completed else EXIT_SOLVER_STOPPED


# `sneeze --dim 3`: what the config does not set. A quarter of the bath with mirror planes,
# sized so that the wall (0.5 mm) is 3.3 cells across (h_body 0.15 mm, fibre tracts 0.1 mm)
# while the bath coarsens within 1 mm of the body; steps of 60 s; the block solver with exact
# Newton, its preconditioner set up afresh each iteration (kept: 50-100 % more Krylov iterations
# here, slower; benchmarks/results/sneeze_3d.md)
DEFAULT_3D = {"sponge": {"mirror": True, "body_layer": 0.1, "body_grading": 1.0, "fibre_grading": 0.5,
                         "h_bath": 1.0, "h_surface": 0.15},
              # the 2D defaults' model (water viscosity, pump, plug, the ring at 0.05, k = 1.5e-12 m^2);
              # benchmarks/sneeze_3d.py measures the pump-off variant (PUMP_OFF_3D there)
              "protocol": {"front_width": 0.5},
              "time": {"dt": 60.0}, "output": {"interval": 60.0},
              # Newton to 1e-11: the block solver's Krylov residual floors at 5e-12 in the valves' steps
              "solver": {"linear_solver": "block", "reuse_jacobian": False, "atol": 1e-11}}


def sneeze_overrides(dim: int | None, given: dict) -> dict:
    """The sections ``--dim`` adds to a sneeze configuration whose tables are ``given``: the
    dimension and, in 3D, what of :data:`DEFAULT_3D` the file does not set. A file that names
    ``[solver] linear_solver`` keeps that solver's own defaults."""
    if dim is None:
        return {}
    overrides = {"sponge": {"dim": dim}}
    if dim == 3:
        for section, values in DEFAULT_3D.items():
            if section == "solver" and "linear_solver" in given.get(section, {}):
                continue
            unset = {k: v for k, v in values.items() if k not in given.get(section, {})}
            if unset:
                overrides.setdefault(section, {}).update(unset)
    return overrides


def _cmd_sneeze(args) -> int:
    from .sneeze_config import load_sneeze_config

    cfg = load_sneeze_config(args.config, sneeze_overrides(args.dim, _peek_toml(args.config)))
    from .checkpoint import StopRequest
    from .parallel import root_print, world
    from .sneeze import run_sneeze

    with StopRequest() as stop:  # SIGINT/SIGTERM: finish the step, write a checkpoint, exit
        result = run_sneeze(cfg, args.output, world(), progress=not args.quiet, restart=args.restart, stop=stop)
    root_print(f"sneeze: {result.message} ({result.steps} steps, {result.wall_time:.1f} s); wrote "
               f"{', '.join(sorted({Path(f).name for f in result.files}))} to {args.output}")
    return EXIT_OK if result.completed else EXIT_SOLVER_STOPPED


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="porodolfinx",
        description="Active porous media: an elastic, muscle-driven matrix in an incompressible fluid.")
    parser.add_argument("--version", action="version", version=f"porodolfinx {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, func, help_text: str, output: bool = True):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("config", nargs="?", default=None, help="TOML configuration file (default: built-in defaults)")
        if output:
            p.add_argument("--output", "-o", type=Path, default=Path("output") / name, help="output directory")
            p.add_argument("--quiet", "-q", action="store_true", help="no progress line")
        p.set_defaults(func=func)
        return p

    run = add("run", _cmd_run, "solve the model with FEniCSx on the periodic interval [-L, L) (MPI-parallel)")
    run.add_argument("--restart", type=Path, default=None, metavar="DIR",
                     help="continue from the checkpoint in DIR/checkpoint (same number of MPI ranks)")
    add("reduced1d", _cmd_reduced1d, "solve the paper's reduced 1D equations for the back-to-labels maps")
    validate = add("validate", _cmd_validate, "check a configuration file (run or sneeze) and exit", output=False)
    validate.add_argument("--sneeze", action="store_true",
                          help="check as a sneeze configuration (automatic when it has a sneeze-only section)")
    sneeze = add("sneeze", _cmd_sneeze, "a sponge in its water bath contracts and expels water (2D or 3D, MPI-parallel)")
    sneeze.add_argument("--dim", type=int, choices=(2, 3), default=None,
                        help="2D section (default) or the 3D quarter model (about 25 min on 2 ranks)")
    sneeze.add_argument("--restart", type=Path, default=None, metavar="DIR",
                        help="continue from the checkpoint in DIR/checkpoint (same number of MPI ranks)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)
    try:
        return args.func(args)
    except ConfigError as err:
        return _error(str(err))
