"""Command-line options shared by the studies that run whole configs through ``fvm.app.run.run``."""
from __future__ import annotations


def add_run_options(ap) -> None:
    """``--set KEY=VALUE ...`` (config overrides for every run) and ``--no-figures``."""
    ap.add_argument("--set", nargs="*", default=[], help="config overrides for every run (KEY=VALUE)")
    ap.add_argument("--no-figures", action="store_true", help="the runs' own figures/ not drawn (`python -m fvm plot "
                                                              "DIR` draws them later)")


def run_options(args) -> dict:
    """The keyword arguments of ``fvm.app.run.run`` that those options give."""
    return dict(overrides=args.set, figures=not args.no_figures)
