"""``uneven reproduce``: both paper scenarios and the paper's claims (the main job)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uneven.cli.common import (
    EXIT_CODES,
    OUTPUT_RULE,
    UNITS_HELP,
    add_engine_option,
    add_output_options,
    engine_overrides,
    progress_bar,
)
from uneven.cli.run import format_summary


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run both paper scenarios into DIR/<scenario>/ and check the paper's claims."""
    from uneven.reports import outdir, outputs
    from uneven.studies.paper import PAPER_SCENARIOS, check_claims, format_claims
    from uneven.studies.run import run

    out = Path(args.out)
    results = {}
    with outdir.atomic_directory(out, overwrite=args.overwrite, command="reproduce") as tmp:
        for name in PAPER_SCENARIOS:
            progress, close = progress_bar(name, args.quiet)
            try:
                results[name] = run(name, engine_overrides(args), progress=progress)
            finally:
                close()
            outputs.write_run(results[name], tmp / name)
            print(format_summary(results[name], out / name))
            print()
        claims = check_claims(results)
        outputs.write_json(tmp / "claims.json", {"claims": claims})
    print(format_claims(claims))
    held = sum(c["holds"] for c in claims)
    print(f"\n{held} of {len(claims)} claims of the paper hold; details in {out}/claims.json")
    return 0 if held == len(claims) else 1


def register(sub: Any) -> None:
    """Add ``uneven reproduce`` to the command's subparsers."""
    p = sub.add_parser(
        "reproduce",
        help="run both paper scenarios and check the paper's claims (the main job)",
        description="Run rotating-surface and jointed-toe into DIR/<scenario>/ and print, for every claim "
        "of the paper, the measured value and whether it holds (also in DIR/claims.json). " + OUTPUT_RULE + ".",
        epilog=UNITS_HELP + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_engine_option(p)
    add_output_options(p)
    p.set_defaults(func=cmd_reproduce)
