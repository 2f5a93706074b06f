"""``proprio-safe campaign SPEC.toml [--backend local|ray] [--address ADDR] [--out DIR]
[--jobs N]`` and ``proprio-safe campaign summary DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..campaign.deps import require
from .args import positive_int

#: The shipped example specs (package data of :mod:`proprio_safe.campaign`).
EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "campaign" / "specs"


def spec_path(spec: str) -> Path:
    """``spec`` as a path, or the shipped example of that name when no such file exists."""
    path = Path(spec)
    if not path.is_file() and (EXAMPLES_DIR / f"{spec}.toml").is_file():
        return EXAMPLES_DIR / f"{spec}.toml"
    return path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Adds the ``campaign`` command to the ``proprio-safe`` parser."""
    examples = ", ".join(sorted(p.name for p in EXAMPLES_DIR.glob("*.toml")))
    p = subparsers.add_parser(
        "campaign", help="run a campaign spec (many seeded runs) or summarise its folder",
        description="Run the rows of a campaign spec not yet in its folder's table (Parquet), "
        "or 'campaign summary DIR' to print and plot success rates and metric distributions "
        f"per axis. Example specs ship in {EXAMPLES_DIR} ({examples}); see docs/campaigns.md.",
    )
    p.add_argument("spec", metavar="SPEC.toml|summary",
                   help="the campaign spec (or the name of a shipped example), or 'summary' "
                   "followed by a campaign folder")
    p.add_argument("folder", nargs="?", metavar="DIR", help="(summary) the campaign folder")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray")
    p.add_argument("--address", default=None,
                   help="Ray cluster address ('auto', HOST:PORT); default: a local Ray")
    p.add_argument("--out", default=None,
                   help="campaign folder (default out/campaigns/<campaign name>)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="parallel runs (default: the CPUs of this machine or of the cluster)")
    p.add_argument("--retries", type=int, default=1,
                   help="new attempts of a run whose worker died (default 1)")
    p.add_argument("--retry-failed", action="store_true",
                   help="also re-run rows that ended in an error or a timeout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plot", default=None,
                   help="(summary) figure path (default DIR/summary.png)")
    p.add_argument("--metric", action="append", default=None,
                   help="(summary) a metric column to show; repeat for several")
    p.set_defaults(func=_cmd_campaign)


def _cmd_campaign(args: argparse.Namespace) -> int:
    if args.spec == "summary":
        return _cmd_summary(args)
    if args.folder is not None:
        raise ValueError(f"campaign: unexpected argument {args.folder!r} after the spec")
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs: {args.jobs} (expected >= 1)")
    if args.retries < 0:
        raise ValueError(f"--retries: {args.retries} (expected >= 0)")
    require("pyarrow", "the campaign command")
    require("pebble" if args.backend == "local" else "ray", f"the {args.backend} backend")
    from ..campaign.backends import make_backend
    from ..campaign.driver import describe, run_campaign
    from ..campaign.spec import load_spec

    spec = load_spec(spec_path(args.spec))
    out = Path(args.out) if args.out else Path("out/campaigns") / spec.name
    backend = make_backend(args.backend, jobs=args.jobs, address=args.address)
    report = run_campaign(spec, out, backend, retries=args.retries,
                          retry_failed=args.retry_failed, quiet=args.quiet)
    print(describe(report))
    return 0 if set(report.statuses) <= {"ok"} else 1


def _cmd_summary(args: argparse.Namespace) -> int:
    if args.folder is None:
        raise ValueError("campaign summary: expected the campaign folder (DIR)")
    require("pyarrow", "campaign summary")
    from ..campaign.summary import load_results, plot_summary, summary_text

    res = load_results(args.folder)
    if res.n == 0:
        raise ValueError(f"{args.folder}: the table has no rows yet")
    print(summary_text(res, args.metric), end="")
    path = plot_summary(res, args.plot or Path(args.folder) / "summary.png", args.metric)
    print(f"wrote {path}")
    return 0
