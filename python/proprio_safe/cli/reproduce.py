"""The ``proprio-safe reproduce`` command: every experiment of the paper's Sec. V in one report.

``proprio-safe reproduce [--out DIR] [--jobs N] [--quick] [--quiet]`` writes ``DIR/report.md``,
``DIR/report.html`` (figures embedded) and ``DIR/report.json`` (default DIR: ``out/reproduce``).
The exit code is 0 when every acceptance check of every experiment passed, 1 otherwise, 2 on a
usage error.
"""

from __future__ import annotations

import argparse
from typing import Any

from .args import positive_int


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..reproduce.plan import FULL, QUICK
    from ..reproduce.run import reproduce

    outcome = reproduce(args.out, QUICK if args.quick else FULL, jobs=args.jobs,
                        quiet=args.quiet)
    for t in outcome.tables:
        n = sum(bool(r.passed) for r in t.checks)
        state = "error" if t.error is not None else f"{n}/{len(t.checks)} checks"
        print(f"{t.section:9s} {t.title:66s} {state:12s} {'PASS' if t.passed else 'FAIL'}")
    print(f"{'PASS' if outcome.passed else 'FAIL'} in {outcome.wall_s:.0f} s; report: "
          f"{outcome.files['md']} and {outcome.files['html']}")
    return 0 if outcome.passed else 1


def register(subparsers: Any) -> None:
    """Adds ``reproduce`` to the top-level sub-parsers (the object returned by
    ``ArgumentParser.add_subparsers``) and sets its ``func``."""
    text = "every experiment of the paper's Sec. V into one report (Markdown and HTML)"
    p = subparsers.add_parser(
        "reproduce", help=text,
        description=f"Runs {text}: terrain maps and planes (three resolutions, both "
        "baselines), contact estimation, state estimation over 10 seeds, the cliff with and "
        "without CBFs and the turn left, and the local CBF. Each table sets the paper's value "
        "next to ours, the acceptance bound and pass/fail. Exit code 0 when every check "
        "passed, 1 otherwise.")
    p.add_argument("--out", default="out/reproduce", metavar="DIR",
                   help="output folder DIR of DIR/report.md, DIR/report.html (figures embedded), "
                   "DIR/report.json and DIR/figures/ (default out/reproduce)")
    p.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                   help="worker processes for the independent runs (default 1)")
    p.add_argument("--quick", action="store_true",
                   help="short walks and 2 state seeds: a smoke run of the whole pipeline "
                   "(the bounds are meant for the full run)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_cmd_reproduce)
