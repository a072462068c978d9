"""The `homeo` command line, the one place that wires every room (the maths of `homeo`, the units,
the world and experiments of `sim`): parse, then call one function. User mistakes (`HomeoError`)
are printed as one line on stderr with exit status 2; any other exception is a bug in homeo, said in
one line naming where its traceback was written, exit status 70 (`last_resort`). `python -m sim.cli`
runs it in process."""

import argparse
import os
import sys
import tempfile
import traceback
from pathlib import Path

from homeo.errors import HomeoError


def _gradcheck(args):
    from homeo.gradcheck import format_table, gradcheck

    rows = gradcheck(seed=args.seed)
    print(format_table(rows))
    worst = max(max(r.closed_vs_casadi, r.closed_vs_fd, r.regularised_vs_casadi) for r in rows)
    print(f"worst relative error {worst:.2e} ({'ok' if worst <= 1e-8 else 'FAILED'}: tolerance 1e-8)")
    return 0 if worst <= 1e-8 else 1


def _demo(args):
    from sim.config import check_output_dir
    from sim.demo import demo, describe

    if args.out is not None:
        check_output_dir(args.out, "--out")
    print("demo: the homeokinetic unit drives the hexapod from rest, sensor noise on", flush=True)
    overrides = [f"seed={args.seed}"] if args.seed is not None else []
    result = demo(out=args.out, duration=args.duration, overrides=overrides)
    print(describe(result))
    if args.story:
        from sim.experiments.story import story_beside

        print(
            "demo: virtual-leg exploration → reward-weighted gait matrix → closed-loop walk "
            "(20 simulated minutes, about a minute)",
            flush=True,
        )
        print(story_beside(result.folder, seed=args.seed or 0))
    return 0


def _run(args):
    from sim.config import load_config
    from sim.demo import describe

    if args.resume:
        from sim.run import resume_run

        given = [
            f
            for f, v in (
                ("--controller", args.controller),
                ("--duration", args.duration),
                ("--seed", args.seed),
                ("--set", args.set),
                ("--out", args.out),
                ("an environment file", args.config != "environment.toml"),
            )
            if v
        ]
        if given:
            raise HomeoError(
                f"--resume {args.resume}: continues the run with the config.toml of its folder; "
                f"{', '.join(given)} cannot be combined with it"
            )

        print(describe(resume_run(args.resume)))
        return 0
    config = load_config(
        args.config, overrides=args.set, controller=args.controller, duration=args.duration, seed=args.seed
    )
    from sim.config import check_output_dir, csv_bytes
    from sim.run import run

    out = args.out or config["output"]["dir"]
    check_output_dir(out, "--out" if args.out else f"{args.config}: output.dir", csv_bytes(config))

    def on_start(folder):
        args.folder = folder  # where a bug's traceback goes (last_resort)
        print(f"writing {folder}", flush=True)

    print(describe(run(config, out=args.out, where=args.config, on_start=on_start)))
    return 0


def _bench(args):
    from sim.bench import bench_cosim, format_cosim

    if args.what in ("fmu", "all"):
        from homeo.fmu.step_bench import bench_fmu, format_bench

        print(format_bench(bench_fmu()))
    if args.what in ("cosim", "all"):
        duration = 60.0 if args.duration is None else args.duration
        print(format_cosim(bench_cosim(args.config, duration=duration, repeats=args.repeats)))
    if args.what in ("sweep", "all"):
        from sim.bench import bench_sweep, format_bench_sweep

        print(format_bench_sweep(bench_sweep()))
    if args.what in ("experiment", "all"):
        from sim.bench import bench_experiment, format_experiment

        print(format_experiment(bench_experiment(args.figure, fast=not args.full)))
    if args.what in ("world-fmu", "all"):
        from sim.world_fmu_bench import bench_world_fmu, format_world_fmu

        duration = 20.0 if args.duration is None else args.duration
        print(format_world_fmu(bench_world_fmu(args.config, duration=duration, repeats=args.repeats)))
    return 0


def _fmu_build(args):
    from homeo.fmu.build import build_all, build_declaration
    from homeo.units.modelica_plant import build_modelica, build_shipped

    if args.unit and args.modelica:
        raise HomeoError("--unit and --modelica: build one at a time")
    if args.unit:
        if args.set or args.model:
            raise HomeoError(
                "--set and --model apply to --modelica only; a --unit takes its values from declare()"
            )
        built = build_declaration(args.unit, out=args.out, force=args.force)
    elif args.modelica:
        overrides = dict(parse_parameter(s) for s in args.set)
        built = build_modelica(
            args.modelica,
            model=args.model,
            internal_steps=args.internal_steps,
            step_size=args.step_size,
            overrides=overrides,
            dist=args.out,
            force=args.force,
        )
    else:
        from sim.hexapod_fmu import build_hexapod

        built = (
            build_all(force=args.force) + build_shipped(force=args.force) + [build_hexapod(force=args.force)]
        )
    for b in built:
        if not args.quiet or b.rebuilt:
            print(f"{'built  ' if b.rebuilt else 'current'} {b.path}")
    return 0


def parse_parameter(text):
    """'N=4' → ('N', 4.0) for `homeo fmu build --modelica … --set`."""
    key, sep, value = text.partition("=")
    try:
        return key.strip(), float(value)
    except ValueError:
        raise HomeoError(f"--set {text!r}: expected PARAM=NUMBER, e.g. N=4") from None


def _ssp_export(args):
    from sim.config import load_config
    from sim.ssp import export_ssp

    notes = export_ssp(load_config(args.config, overrides=args.set), args.out, where=args.config)
    print(f"wrote {args.out}")
    for note in notes:
        print(f"  note: {note}")
    return 0


def _ssp_gait(args):
    from sim.experiments.story import gait
    from sim.gait_ssp import export_gait

    H, cfg, walk = gait(seed=args.seed, fast=args.fast, config=args.config, settings=args.set)
    seconds = walk if args.walk_seconds is None else args.walk_seconds
    env = dict(
        control_interval=cfg.control_interval, robot=cfg.robot, physics=cfg.physics, noise=cfg.eval_noise
    )
    notes = export_gait(H, args.out, seconds=seconds, seed=cfg.seed, **env)
    print(
        f"wrote {args.out} (the story's learned H, {cfg.explore_seconds:g} s of exploration, seed {cfg.seed})"
    )
    print(f"wrote {Path(args.out).with_suffix('.toml')} (the same closed loop for homeo run)")
    for note in notes:
        print(f"  note: {note}")
    return 0


def _ssp_run(args):
    from sim.ssp_run import run_ssp

    c = run_ssp(args.file, args.tool, stop_time=args.stop_time, coupling=args.coupling)
    print(c.line(args.file))
    return 0


def _fmu_check(args):
    from homeo.fmu.check import check_all

    verdicts = check_all(args.paths, ports=args.ports)
    for v in verdicts:
        print(v.line())
    return 0 if all(v.ok for v in verdicts) else 1


def _fmu_docs(args):
    from homeo.fmu.docs import write_reference

    print(f"wrote the unit tables of {write_reference()}")
    return 0


def _reproduce(args):
    from sim.config import check_output_dir
    from sim.experiments.reproduce import reproduce

    check_output_dir(args.out, "--out")

    kw = dict(
        seeds=args.seeds,
        workers=args.workers,
        scheduler=args.scheduler,
        connect_timeout=args.connect_timeout,
        worker_timeout=args.worker_timeout,
        settings=args.set,
        config=args.config,
    )
    print(reproduce(args.figure, out=args.out, fast=args.fast, **kw))
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse without prefix matching: `--seed 3` is an error, not silently `--seeds 3`."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)


def build_parser():
    parser = _Parser(
        prog="homeo",
        description="Guided self-organisation for robot learning: homeokinetic, actor-critic "
        "and correlation learners as FMI units on a PyBullet hexapod.",
        epilog="A user mistake (a bad file, key or value) is reported in one line on stderr, exit status 2; "
        "a bug in homeo in one line naming the file its traceback went to, exit status 70.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("gradcheck", help="verify the homeokinetic gradient (closed form, CasADi, FD)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_gradcheck)

    p = sub.add_parser("demo", help="build the units if needed and run the default environment")
    p.add_argument("--out", default=None, help="folder for run folders (default: output.dir, runs/)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default 60)")
    p.add_argument(
        "--story",
        action="store_true",
        help="then the whole story: exploration → learned gait matrix → walking (make demo)",
    )
    p.add_argument("--seed", type=int, default=None, help="root seed of the run and of the story (default 0)")
    _progress_options(p)
    p.set_defaults(func=_demo)

    p = sub.add_parser("run", help="run a co-simulation environment and write a run folder")
    p.add_argument("config", nargs="?", default="environment.toml", help="environment file")
    p.add_argument("--controller", metavar="PATH", help="swap the controller FMU (its own defaults)")
    p.add_argument("--duration", type=float, metavar="S", help="simulated seconds")
    p.add_argument("--seed", type=int, metavar="N", help="root seed")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any key, e.g. physics.dt=0.005 (repeatable)",
    )
    p.add_argument("--out", metavar="DIR", help="folder for run folders (default: output.dir)")
    p.add_argument(
        "--resume", metavar="DIR", help="continue the run interrupted (SIGINT/SIGTERM) in run folder DIR"
    )
    _progress_options(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("fmu", help="build, check and document the FMI co-simulation units")
    fmu = p.add_subparsers(dest="fmu_command", required=True, parser_class=_Parser)
    q = fmu.add_parser("build", help="build every unit into fmus/dist/fmi2 and fmus/dist/fmi3 (when changed)")
    q.add_argument("--quiet", action="store_true", help="print only the units that were rebuilt")
    q.add_argument("--force", action="store_true", help="rebuild even when nothing changed")
    q.add_argument(
        "--unit",
        metavar="FILE.py",
        help="build only the unit this file's declare() returns, its model folder relative to the file "
        "(fmus/README.md, 'Adding a unit'); written to a dist/ folder beside it unless --out",
    )
    q.add_argument("--modelica", metavar="FILE.mo", help="build only this Modelica plant (docs/modelica.md)")
    q.add_argument(
        "--model", metavar="NAME", help="--modelica: the model to build (default: the file's stem)"
    )
    q.add_argument(
        "--internal-steps",
        type=int,
        default=10,
        metavar="N",
        help="--modelica: RK4 steps per communication step (the unit's internal_steps start value)",
    )
    q.add_argument(
        "--step-size",
        type=float,
        default=0.02,
        metavar="H",
        help="--modelica: the default experiment's step size (s)",
    )
    q.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="PARAM=VALUE",
        help="--modelica: recompile with this parameter value (e.g. N=4 for an array size)",
    )
    q.add_argument(
        "--out",
        metavar="DIR",
        help="--modelica, --unit: write DIR/fmi2 and DIR/fmi3 (default fmus/dist; for --unit, dist/ beside the file)",
    )
    q.set_defaults(func=_fmu_build)
    q = fmu.add_parser("check", help="validate units, test determinism and FMU state round trips")
    q.add_argument("paths", nargs="+", metavar="PATH", help=".fmu files")
    q.add_argument(
        "--ports",
        action="store_true",
        help="also check the port convention (x inputs, y outputs, reward r) when an FMU does not claim it",
    )
    q.set_defaults(func=_fmu_check)
    q = fmu.add_parser("docs", help="rewrite the unit tables of docs/fmu_reference.md from the declarations")
    q.set_defaults(func=_fmu_docs)

    p = sub.add_parser("ssp", help="the co-simulation system as an SSP file that other masters run")
    ssp = p.add_subparsers(dest="ssp_command", required=True, parser_class=_Parser)
    q = ssp.add_parser(
        "export", help="write the environment's world, units, connections and parameters as .ssp"
    )
    q.add_argument("config", help="environment file (the hexapod, or a [world] fmu)")
    q.add_argument("--out", required=True, metavar="FILE.ssp", help="the SSP file to write")
    q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override any key")
    q.set_defaults(func=_ssp_export)
    q = ssp.add_parser("gait", help="learn the story's gait H and write its closed loop as .ssp")
    q.add_argument("--out", required=True, metavar="FILE.ssp", help="the SSP file to write (and FILE.toml)")
    q.add_argument("--seed", type=int, default=0, help="root seed of the exploration and the walk")
    q.add_argument("--fast", action="store_true", help="the story's short version (seconds)")
    q.add_argument("--config", default=None, metavar="FILE.toml", help="an experiment file for the story")
    q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a story setting")
    q.add_argument(
        "--walk-seconds", type=float, default=None, help="the walk's duration (default: the story's)"
    )
    q.set_defaults(func=_ssp_gait)
    q = ssp.add_parser("run", help="run an exported .ssp in FMPy, libcosim or homeo and compare with homeo")
    q.add_argument("file", metavar="FILE.ssp", help="an SSP file written by homeo ssp export")
    q.add_argument("--tool", required=True, choices=("fmpy", "libcosim", "homeo"), help="the master")
    q.add_argument("--stop-time", type=float, default=None, help="seconds (default: its DefaultExperiment)")
    q.add_argument(
        "--coupling",
        default="jacobi",
        choices=("gauss-seidel", "jacobi", "jacobi-from-zero"),
        help="--tool homeo: homeo's coupling on the SSP's files, against homeo run of its environment",
    )
    q.set_defaults(func=_ssp_run)

    p = sub.add_parser("bench", help="benchmarks printed as ratios measured side by side")
    p.add_argument(
        "what",
        choices=["fmu", "cosim", "sweep", "experiment", "world-fmu", "all"],
        help="fmu: the 12×12 unit vs the numpy step; cosim: full loop vs bare physics loop; "
        "sweep: 2 worker processes vs 1; experiment: one figure on the FMU backend vs the numpy backend; "
        "world-fmu: the hexapod world FMU vs the native world",
    )
    p.add_argument(
        "--figure",
        default="fig4",
        choices=["fig4", "fig5", "fig8", "fig9", "direction"],
        help="experiment: the figure to run (default fig4)",
    )
    p.add_argument("--full", action="store_true", help="experiment: the full figure, not fast mode")
    p.add_argument("--config", default="environment.toml", help="environment file (cosim)")
    p.add_argument(
        "--duration", type=float, default=None, help="simulated seconds per repeat (cosim 60, world-fmu 20)"
    )
    p.add_argument("--repeats", type=int, default=3, help="alternating repeats (cosim)")
    _progress_options(p)
    p.set_defaults(func=_bench)

    p = sub.add_parser(
        "reproduce", help="reproduce a figure of the seed paper (fig2 … fig9) or the direction study"
    )
    from sim.experiments.registry import EXPERIMENTS

    p.add_argument("figure", choices=list(EXPERIMENTS))
    p.add_argument("--fast", action="store_true", help="the short version (seconds, not minutes)")
    p.add_argument(
        "--seeds",
        type=int,
        metavar="N",
        help="fig3: seeds per condition (default 10); fig8: seeds (default 6); direction: seeds (default 10)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="W",
        help="run the tasks on W local worker processes (at most one per task; default: 2 for the "
        "experiments that sweep seeds or candidates, none — this process — for the others)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the tasks on the Dask cluster at ADDRESS, e.g. tcp://host:8786 (every experiment)",
    )
    p.add_argument(
        "--connect-timeout",
        type=float,
        metavar="S",
        help="with --scheduler: seconds for the scheduler to answer (default 10)",
    )
    p.add_argument(
        "--worker-timeout",
        type=float,
        metavar="S",
        help="with --scheduler: seconds the cluster may have no worker before the run stops (default 60)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key of the experiment file (repeatable): the environment's keys "
        "(robot.servo=pd, physics.dt=0.005, seed=3, units.correlation.fmu=PATH, "
        "units.actor_critic.parameters.propagate_mode=1) and experiment.KEY=VALUE, or a shorthand "
        "(gain=2.5, backend=numpy, fmu_correlation=PATH, actor_critic.propagate_mode=1; docs/cli.md)",
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        help="an experiment file (TOML, docs/environment.md; e.g. a result folder's config.toml) "
        "read over the experiment's own sim/experiments/<name>.toml",
    )
    p.add_argument("--out", default="runs", metavar="DIR", help="folder for the figure folders")
    _progress_options(p)
    p.set_defaults(func=_reproduce)
    return parser


def _progress_options(p):
    """--quiet / --progress of the long commands (the progress line on stderr, sim.progress)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--quiet", dest="progress", action="store_false", default=None, help="no progress line on stderr"
    )
    g.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        help="a progress line on stderr even when it is not a terminal (default: only on a terminal)",
    )


def _command_label(args):
    """'reproduce fig8', 'bench cosim', 'run', … : the first words of the progress line."""
    what = getattr(args, "figure", None) or getattr(args, "what", None)
    return f"{args.command} {what}" if what else args.command


def last_resort(args, error):
    """An exception that is not a `HomeoError` is a bug in homeo: its traceback goes to
    traceback.txt in the run folder when there is one (`args.folder`), else to a temporary file, and
    one line on stderr names the exception and that file; exit status 70 (EX_SOFTWARE)."""
    text = "".join(traceback.format_exception(error))
    folder = getattr(args, "folder", None)
    try:
        if folder is not None and Path(folder).is_dir():
            path = Path(folder) / "traceback.txt"
            path.write_text(text, encoding="utf-8")
        else:
            fd, name = tempfile.mkstemp(prefix="homeo-bug-", suffix=".txt")
            with open(fd, "w", encoding="utf-8") as f:
                f.write(text)
            path = name
        written = f"the traceback is in {path}"
    except Exception as e:  # a full disk: still one line
        written = f"the traceback could not be written ({type(e).__name__}: {e})"
    message = " ".join(str(error).split())
    message = message if len(message) <= 300 else message[:299] + "…"
    print(
        f"homeo {args.command}: a bug in homeo: {type(error).__name__}"
        f"{': ' + message if message else ''}; {written}; please report it",
        file=sys.stderr,
    )
    return 70


def main(argv=None):
    os.environ.setdefault("MPLBACKEND", "Agg")  # the commands write figures to files only
    args = build_parser().parse_args(argv)
    from sim import progress

    progress.configure(getattr(args, "progress", None))
    try:
        with progress.command(_command_label(args)):
            return args.func(args)
    except HomeoError as e:
        print(f"homeo {args.command}: {e}", file=sys.stderr)
        return getattr(e, "exit_status", 2)  # 2: a user mistake; 128 + signal: interrupted
    except KeyboardInterrupt:
        print(f"homeo {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        return last_resort(args, e)


if __name__ == "__main__":
    sys.exit(main())
