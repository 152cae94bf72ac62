"""Command line: ``python -m fvm run CONFIG.toml --out DIR [--set table.key=value ...]``,
``python -m fvm resume DIR`` (both also as ``mpiexec -n N python -m fvm ...`` with an MPI
backend: rank 0 runs, the other ranks serve its workers), ``python -m fvm compare A.toml B.toml
--out DIR`` (one run each, then a side-by-side summary), ``python -m fvm check CONFIG.toml``
(validate only), ``python -m fvm estimate CONFIG.toml --cores K`` (predicted wall time, memory and
DEM steps on K cores, fvm.app.estimate), ``python -m fvm plot DIR``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main(argv=None):
    parser = argparse.ArgumentParser(prog="fvm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    overrides = argparse.ArgumentParser(add_help=False)
    overrides.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", dest="overrides",
                           help="change one config key (value as TOML, e.g. material.damping=0.2); repeatable")
    r = sub.add_parser("run", help="run a config", parents=[overrides])
    r.add_argument("config")
    r.add_argument("--out", required=True, help="output directory")
    s = sub.add_parser("resume", help="continue a killed run from its last checkpoint")
    s.add_argument("out")
    c = sub.add_parser("check", help="validate a config and its inputs, do nothing else", parents=[overrides])
    c.add_argument("config")
    k = sub.add_parser("compare", help="run several configs (e.g. one per engine) and compare them",
                       parents=[overrides])
    k.add_argument("configs", nargs="+")
    k.add_argument("--out", required=True, help="output directory (one sub-directory per config)")
    e = sub.add_parser("estimate", help="predicted wall time, memory and DEM steps of a run on K cores",
                       parents=[overrides])
    e.add_argument("config")
    e.add_argument("--cores", required=True, type=_cores, metavar="K",
                   help="cores of the machine or job (MPI: ranks, rank 0 hosts)")
    e.add_argument("--json", metavar="FILE", help="also write the estimate as JSON")
    p = sub.add_parser("plot", help="redraw the figures of a run, or of a compare directory and its summary")
    p.add_argument("out")
    args = parser.parse_args(argv)
    from ..site.column import build_mesh, prepare_motion
    from ..spec import config
    from . import run

    try:
        if args.command in ("run", "resume") and run.serve_if_worker(
                getattr(args, "config", None), args.out, args.command == "resume", getattr(args, "overrides", ())):
            return 0   # a worker (e.g. an MPI rank above 0) that served the host until it closed
        if args.command == "run":
            out = run.run(args.config, args.out, overrides=args.overrides)
            print(f"results in {out}")
        elif args.command == "resume":
            out = run.run(None, args.out, resume=True)
            print(f"results in {out}")
        elif args.command == "compare":
            from ..io.report import summary
            for cfg in args.configs:  # validate everything before any work
                prepare_motion(config.load(cfg, overrides=args.overrides))
            dirs = [run.run(cfg, Path(args.out) / Path(cfg).stem, overrides=args.overrides) for cfg in args.configs]
            print(f"summary: {summary(dirs, args.out)}")
        elif args.command == "check":
            c = config.load(args.config, overrides=args.overrides)
            motion = prepare_motion(c)
            build_mesh(c)
            print(f"{args.config}: ok (engine {c.engine})")
            print("\n".join(check_lines(c, motion)))
        elif args.command == "estimate":
            from .estimate import estimate, format_estimate
            est = estimate(args.config, args.cores, overrides=args.overrides)
            print(format_estimate(est))
            if args.json:
                import json
                Path(args.json).write_text(json.dumps(est, indent=1, default=float))
        elif args.command == "plot":
            from ..io.report import redraw
            for f in redraw(args.out):
                print(f)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except run.RunStopped as exc:  # SIGTERM / SIGUSR1: a safety checkpoint was written
        print(f"run stopped: {exc}", file=sys.stderr)
        return 4
    except RuntimeError as exc:  # engine failures (dead worker, equilibrium not reached)
        print(f"run failed: {exc}\n{_after_failure(getattr(args, 'out', None))}", file=sys.stderr)
        return 3
    return 0


def check_lines(c, motion) -> list[str]:
    """What ``check`` prints after "ok": the resolved record, the host's dt and steps (the moduli
    from the engine's cost model where it has one: no DEM start), the flow scheme, the layers, and
    the warnings (each line "warning: ...")."""
    from ..material.registry import available_engines, cost_model_of
    from ..site.column import build_model, describe_flow, describe_host, describe_record, material_groups
    lines, warnings = describe_record(c, motion)
    engine = available_engines()[c.engine]
    model = build_model(c, make=lambda table, n: cost_model_of(engine, table, n, 1) or engine.build(table, n))
    try:
        duration = c.duration if motion is None else min(c.duration or np.inf, motion.duration)
        lines.append(describe_host(model, duration, c))
        flow = describe_flow(model)
        lines += [] if flow is None else [flow]
    finally:
        model.material.close()
    for i, la in enumerate(c.layers):
        keys = ", ".join(f"{k} = {v!r}" for k, v in la.material.items())
        lines.append(f"layer {i + 1} ({la.name}): {la.thickness:g} m in {la.zones} zones, density {la.density:g} "
                     f"kg/m3, K0 {la.k0:g}; [material] {keys}")
    if c.layers:
        groups = material_groups(c, model.mesh.n_zones)[0]
        lines.append(f"materials: {len(groups)} (" + "; ".join(
            f"zones {z.min()}-{z.max()}" for z, _ in groups) + "): layers share one where their [material] differs "
            "only in the engine's per-zone keys")
    return lines + [f"warning: {w}" for w in (*c.warnings, *warnings)]


def _cores(text: str) -> int:
    """--cores: a whole number >= 1 (argparse reports the error with the option's name)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: must be a whole number >= 1")
    return value


def _after_failure(out) -> str:
    """What a failed run left in ``out`` (a run directory, or compare's parent of several)."""
    runs = sorted(Path(out).glob("**/config.toml"), key=lambda p: p.stat().st_mtime) if out else []
    if not runs:
        return "(nothing was written)"
    d = runs[-1].parent   # the run that failed: the one started last
    from .checkpoint import NAME
    if (d / NAME).is_file():
        return f"(results so far are in {d}; `python -m fvm resume {d}` continues from its last checkpoint)"
    if (d / "results.h5").is_file():
        return f"(results so far are in {d}; it failed before its first checkpoint: nothing to resume)"
    return f"({d}: failed before any results were written: nothing to resume)"
