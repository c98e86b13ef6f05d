"""Command line: rebuild the benchmark report from sweep directories without re-running.

    python -m metaopt.report DIR [DIR ...] [--out OUTDIR] [--latex] [--targets 1e2 1 1e-2 ...]
        [--formats png,svg,pdf] [--dpi 300] [--tie-floor 1e-8] [--ioh IOHDIR] [--no-tidy]

Bad input (missing directory, no result.json, a result.json whose fields have the wrong types:
:func:`metaopt.record.check_record_file`, the validation every reader of a record goes through) is
one line on stderr and exit code 2. The report itself is built by :mod:`metaopt.analysis.build`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from metaopt.errors import MetaoptError

if TYPE_CHECKING:
    from metaopt.analysis.build import Report
    from metaopt.analysis.heartbeat import Heartbeat


def _parser() -> argparse.ArgumentParser:
    from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS

    p = argparse.ArgumentParser(
        prog="python -m metaopt.report",
        description="Build tables, rankings, statistics and figures from the result.json files of metaopt runs.",
    )
    p.add_argument(
        "dirs", nargs="+", metavar="DIR", help="run or sweep directories, searched recursively for result.json"
    )
    p.add_argument("--out", default=None, help="output directory (default: <first DIR>/report)")
    p.add_argument("--latex", action="store_true", help="also write the main tables as LaTeX (.tex)")
    p.add_argument(
        "--targets",
        nargs="+",
        type=float,
        default=list(DEFAULT_TARGETS),
        metavar="DF",
        help="target errors dF for success rates, ERT and the ECDF (default: 1e2 ... 1e-8)",
    )
    p.add_argument(
        "--fractions",
        nargs="+",
        type=float,
        default=list(DEFAULT_FRACTIONS),
        metavar="P",
        help="budget fractions of the fixed-budget tables (default: 0.01 0.1 1)",
    )
    p.add_argument("--alpha", type=float, default=0.05, help="significance level of the rank tests (default 0.05)")
    p.add_argument(
        "--formats",
        default="png",
        metavar="LIST",
        help="figure formats, comma-separated among png, svg, pdf (default: png; each more draws every figure again)",
    )
    p.add_argument("--dpi", type=int, default=150, help="resolution of the PNG figures (default 150; 300 for print)")
    p.add_argument(
        "--tie-floor",
        type=float,
        default=1e-8,
        metavar="EPS",
        help="final errors below EPS count as equal in rankings and tests (default 1e-8, as COCO; 0: exact)",
    )
    p.add_argument(
        "--ioh",
        default=None,
        metavar="IOHDIR",
        help="also export the runs in IOHprofiler's format into IOHDIR (for IOHanalyzer)",
    )
    p.add_argument("--no-tidy", action="store_true", help="do not write the tidy table results_tidy.csv (and .parquet)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        from metaopt.analysis.files import find_result_files
        from metaopt.analysis.heartbeat import Heartbeat
        from metaopt.record import check_record_file

        found = find_result_files(args.dirs)
        for path in found:  # a typo fails fast, before pandas, scipy and matplotlib load
            check_record_file(path)
        importing = "loading pandas, scipy and matplotlib"
        with Heartbeat("report", importing) as hb:
            print(f"report: {len(found)} result files; {importing}", file=hb, flush=True)
            rep = _build(args, hb)
    except MetaoptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for note in rep.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"report written to {rep.markdown} ({len(rep.files)} files)")
    return 0


def _build(args: argparse.Namespace, hb: Heartbeat) -> Report:
    """Check the options and build the report; ``hb`` already prints while the heavy imports run."""
    if any(not 0 < p <= 1 for p in args.fractions):
        raise MetaoptError(f"--fractions must lie in (0, 1], got {args.fractions}")
    if any(t < 0 for t in args.targets):
        raise MetaoptError(f"--targets are errors f - f_opt and must be >= 0, got {args.targets}")
    if args.dpi <= 0:
        raise MetaoptError(f"--dpi must be positive, got {args.dpi}")
    if args.tie_floor < 0:
        raise MetaoptError(f"--tie-floor must be >= 0, got {args.tie_floor}")
    from metaopt.analysis.build import build_report

    return build_report(
        args.dirs,
        args.out,
        targets=args.targets,
        fractions=args.fractions,
        latex=args.latex,
        alpha=args.alpha,
        formats=args.formats.split(","),
        dpi=args.dpi,
        tie_floor=args.tie_floor,
        ioh=args.ioh,
        tidy=not args.no_tidy,
        heartbeat=hb,
    )


if __name__ == "__main__":
    sys.exit(main())
