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


def _load_run(args):
    """The configuration of ``porodolfinx run``: the periodic box or the column, with a dt that
    divides t_end and the output interval (refused before any mesh is built)."""
    cfg = load_config(args.config)
    from .timestepping import step_counts

    step_counts(cfg)
    return cfg


def _load_reduced1d(args):
    """The configuration of ``porodolfinx reduced1d``: the periodic interval only."""
    cfg = load_config(args.config)
    if not cfg.domain.periodic:
        raise ConfigError("[domain] periodic = false: the reduced 1D solver solves the periodic interval only; "
                          "run the column with 'porodolfinx run'")
    return cfg


def _load_sneeze(args):
    """The configuration of ``porodolfinx sneeze``: the file, completed by ``--dim`` (in 3D the
    preset porodolfinx/presets/sneeze_3d.toml where the file sets nothing) and the defaults."""
    from .sneeze_config import load_sneeze_config

    return load_sneeze_config(args.config, dim=args.dim)


def _load_cryer(args):
    """The configuration of ``porodolfinx cryer`` (:class:`porodolfinx.cryer.CryerConfig`)."""
    from .cryer import load_cryer_config

    return load_cryer_config(args.config)


def _describe_run(cfg) -> str:
    return f"{cfg.model.kind}, muscle {cfg.muscle.kind}, {cfg.domain.cells} cells, t_end = {cfg.time.t_end}"


def _describe_sneeze(cfg) -> str:
    return f"{cfg.sponge.dim}D, t_end = {cfg.end_time:g} s, dt = {cfg.time.dt:g} s"


def _describe_cryer(cfg) -> str:
    return (f"{cfg.model.kind}, radius {cfg.sphere.radius:g}, {cfg.mesh.cells_per_radius} cells per radius, "
            f"{cfg.steps} steps of {cfg.time.dt:g}")


# subcommand -> (loader of its validated configuration, one line about it, its root dataclass)
def _loaders() -> dict:
    from .config import Config
    from .cryer import CryerConfig
    from .sneeze_config import SneezeConfig

    return {"run": (_load_run, _describe_run, Config), "reduced1d": (_load_reduced1d, _describe_run, Config),
            "sneeze": (_load_sneeze, _describe_sneeze, SneezeConfig),
            "cryer": (_load_cryer, _describe_cryer, CryerConfig)}


def _with_section_hint(err: ConfigError, command: str) -> ConfigError:
    """An unknown section that belongs to another subcommand's files says which one."""
    text = str(err)
    if ": unknown section" not in text or not text.startswith("["):
        return err
    section = text[1:text.index("]")]
    owners = [name for name, (_, _, root) in _loaders().items() if name != command and section in root.sections()]
    if not owners:
        return err
    return ConfigError(f"{text} ([{section}] is a section of '{owners[0]}' files: "
                       f"porodolfinx validate CONFIG --for {owners[0]})")


def _resolved(args, command: str):
    """The validated configuration of ``command`` from ``args``; with ``--print-config`` printed (rank 0)."""
    loader = _loaders()[command][0]
    try:
        cfg = loader(args)
    except ConfigError as err:
        raise _with_section_hint(err, command) from None
    if getattr(args, "print_config", False):
        from .config import dumps_toml
        from .parallel import is_root

        if is_root():
            print(dumps_toml(cfg), end="", flush=True)
    return cfg


def _cmd_validate(args) -> int:
    from .parallel import root_print

    cfg = _resolved(args, args.for_command)
    describe = _loaders()[args.for_command][1]
    comment = "# " if args.print_config else ""  # after the printed configuration: keep it TOML
    root_print(f"{comment}{args.config or '(defaults)'}: valid {args.for_command} configuration ({describe(cfg)})")
    return EXIT_OK


def _cmd_reduced1d(args) -> int:
    cfg = _resolved(args, "reduced1d")
    if args.print_config:
        return EXIT_OK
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
    cfg = _resolved(args, "run")  # refuses a dt that does not divide t_end / the output interval before any mesh
    if args.print_config:
        return EXIT_OK
    from .run import solve_interval
    from .parallel import root_print, world

    from .checkpoint import StopRequest

    comm = world()
    with StopRequest() as stop:  # SIGINT, SIGTERM, SIGUSR1: abandon the step, checkpoint the last, exit
        solution = solve_interval(cfg, comm, progress=not args.quiet, outdir=args.output,
                                  restart=args.restart, stop=stop)
    if comm.rank == 0:
        from .output1d import write_1d_results

        files = write_1d_results(args.output, cfg, solution)
        names = ", ".join(f.name for f in files)
    root_print(f"run: {solution.message}; wrote {names if comm.rank == 0 else ''} to {args.output}")
    comm.Barrier()
    return EXIT_OK if solution.completed else EXIT_SOLVER_STOPPED


def _driver_command(name: str, runner: str):
    """The subcommand ``name`` of a scenario run by the driver: ``runner`` ("module:function",
    imported when run) takes (cfg, outdir, comm, progress, restart, stop) and returns the driver's
    :class:`porodolfinx.driver.RunResult`; exit 0 when it completed, 1 when it stopped early."""
    def command(args) -> int:
        cfg = _resolved(args, name)
        if args.print_config:
            return EXIT_OK
        import importlib

        from .checkpoint import StopRequest
        from .parallel import root_print, world

        module, function = runner.split(":")
        run = getattr(importlib.import_module(module, __package__), function)
        with StopRequest() as stop:  # SIGINT, SIGTERM, SIGUSR1: abandon the step, checkpoint the last, exit
            result = run(cfg, args.output, world(), progress=not args.quiet, restart=args.restart, stop=stop)
        root_print(f"{name}: {result.message} ({result.steps} steps, {result.wall_time:.1f} s); wrote "
                   f"{', '.join(sorted({Path(f).name for f in result.files}))} to {args.output}")
        return EXIT_OK if result.completed else EXIT_SOLVER_STOPPED

    return command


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
            p.add_argument("--print-config", action="store_true",
                           help="print the resolved configuration (every default filled in) and exit without running")
        p.set_defaults(func=func)
        return p

    dim_help = ("2D: the axisymmetric (r, z) section (default; [sponge] coordinates = 'cartesian' for a plane "
                "section), or 3D: the quarter model (defaults: porodolfinx/presets/sneeze_3d.toml; its "
                "three cycles took 1 h 0 min on 2 ranks of an idle 2-core machine, "
                "benchmarks/results/sneeze_3d_protocol.json)")

    run = add("run", _cmd_run, "solve the model with FEniCSx on the periodic interval [-L, L) (MPI-parallel)")
    run.add_argument("--restart", type=Path, default=None, metavar="DIR",
                     help="continue from the checkpoint in DIR/checkpoint (same number of MPI ranks)")
    add("reduced1d", _cmd_reduced1d, "solve the paper's reduced 1D equations for the back-to-labels maps")
    validate = add("validate", _cmd_validate, "check a configuration file for a subcommand and exit", output=False)
    validate.add_argument("--for", dest="for_command", choices=tuple(_loaders()), default="run",
                          help="the subcommand the file is for (default: run)")
    validate.add_argument("--dim", type=int, choices=(2, 3), default=None, help="with --for sneeze: as sneeze --dim")
    validate.add_argument("--print-config", action="store_true", help="also print the resolved configuration")
    sneeze = add("sneeze", _driver_command("sneeze", ".sneeze:run_sneeze"),
                 "a sponge in its water bath contracts and expels water (2D or 3D, MPI-parallel)")
    sneeze.add_argument("--dim", type=int, choices=(2, 3), default=None, help=dim_help)
    sneeze.add_argument("--restart", type=Path, default=None, metavar="DIR",
                        help="continue from the checkpoint in DIR/checkpoint (same number of MPI ranks)")
    cryer = add("cryer", _driver_command("cryer", ".cryer:run_cryer"),
                "Cryer's sphere: sudden compression of a drained poroelastic sphere, against "
                "Cryer's series (MPI-parallel)")
    cryer.add_argument("--restart", type=Path, default=None, metavar="DIR",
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
