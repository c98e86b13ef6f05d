"""COCO's post-processing of bbob sweeps: ``python -m metaopt.coco SWEEP_DIR [SWEEP_DIR ...] [--out DIR]``.

A bbob job writes COCO's data into ``<job dir>/coco`` (:mod:`problems.bbob`). cocopp takes one folder
per algorithm, so this command

1. gathers the jobs' data by optimiser (COCO's ``algId``, the optimiser's registry name) into
   ``<out>/exdata/<algId>/<job dir name>/`` (copies: cocopp's walk does not follow links);
2. runs cocopp on those folders, ``python -m cocopp -o <out>/ppdata <out>/exdata/<algId> ...``: its
   HTML pages, figures and tables beside the best-2009 reference (``<out>/ppdata/index.html``);
3. writes the comparison with best-2009 per function group and dimension
   (:func:`metaopt.analysis.bbob.reference_table`) to ``<out>/reference.md`` and ``reference.csv``.

``<out>`` defaults to ``<first sweep dir>/coco``. ``--no-cocopp`` skips step 2 (the table only);
``--dim D`` (repeatable) keeps the jobs of those dimensions; ``--cocopp-option=OPT`` passes an option
to cocopp (``--no-rld-single-fcts``: no ECDF per function).
cocoex and cocopp come with ``pip install "metaopt[coco]"``.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from metaopt.errors import MetaoptError
from metaopt.result import write_atomic

_ALG_ID = re.compile(r"algId\s*=\s*'([^']*)'")
_DIM = re.compile(r"DIM\s*=\s*(\d+)")
COCO_FOLDER = "coco"  # as problems.bbob.COCO_FOLDER; not imported: metaopt does not import the problems package


def coco_folders(sweeps: Sequence[Path], dims: Sequence[int] = ()) -> dict[str, list[Path]]:
    """The jobs' COCO folders (``<job dir>/coco`` with an ``.info`` file) by algId, in path order;
    only those of the dimensions ``dims`` when given."""
    out: dict[str, list[Path]] = {}
    for sweep in sweeps:
        for info in sorted(sweep.glob(f"*/{COCO_FOLDER}/*.info")):
            text = info.read_text(encoding="utf-8", errors="replace")
            m, dim = _ALG_ID.search(text), _DIM.search(text)
            if m and (not dims or (dim is not None and int(dim.group(1)) in dims)):
                out.setdefault(m.group(1), []).append(info.parent)
    return {k: sorted(set(v)) for k, v in sorted(out.items())}


def gather(sweeps: Sequence[Path], exdata: Path, dims: Sequence[int] = ()) -> dict[str, Path]:
    """Copy every job's COCO data (of ``dims`` when given) into ``exdata/<algId>/<job dir name>``;
    return the folder per algId."""
    found = coco_folders(sweeps, dims)
    if not found:
        raise MetaoptError(
            f"no COCO data under {', '.join(map(str, sweeps))} (<job dir>/{COCO_FOLDER}/*.info): "
            "is it a sweep of problem=bbob?"
        )
    if exdata.exists():
        shutil.rmtree(exdata)  # gathered before: gather again, the sweep may have grown
    folders = {}
    for alg, jobs in found.items():
        folder = exdata / alg
        for job in jobs:
            name = job.parent.name if len(sweeps) == 1 else f"{job.parent.parent.name}_{job.parent.name}"
            shutil.copytree(job, folder / name)
        folders[alg] = folder
    return folders


def run_cocopp(folders: Sequence[Path], out: Path, options: Sequence[str] = ()) -> None:
    """cocopp's own post-processing of ``folders`` (one per algorithm) into ``out``, with cocopp's ``options``."""
    import warnings

    try:
        with warnings.catch_warnings():  # importing cocopp tries its online data archive, and warns offline
            warnings.simplefilter("ignore")
            import cocopp
    except ImportError:
        raise MetaoptError('cocopp is not installed: pip install "metaopt[coco]"') from None
    import matplotlib

    matplotlib.use("Agg")
    cocopp.main([*options, "-o", str(out), *(str(f) for f in folders)])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m metaopt.coco", description=__doc__.split("\n")[0])
    parser.add_argument("sweeps", nargs="+", type=Path, help="sweep directories of problem=bbob jobs")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default <first sweep>/coco)")
    parser.add_argument("--no-cocopp", action="store_true", help="only the reference table, not cocopp's pages")
    parser.add_argument("--dim", type=int, action="append", default=[], help="only this dimension (repeatable)")
    parser.add_argument(
        "--cocopp-option",
        action="append",
        default=[],
        metavar="OPT",
        help="an option for cocopp, e.g. --cocopp-option=--no-rld-single-fcts (repeatable)",
    )
    args = parser.parse_args(argv)
    try:
        for s in args.sweeps:
            if not s.is_dir():
                raise MetaoptError(f"{s} is not a directory (give sweep directories of problem=bbob jobs)")
        out: Path = args.out if args.out is not None else args.sweeps[0] / COCO_FOLDER
        out.mkdir(parents=True, exist_ok=True)
        folders = gather(args.sweeps, out / "exdata", args.dim)
        print(f"COCO data of {', '.join(folders)} gathered in {out / 'exdata'}")
        if not args.no_cocopp:
            run_cocopp(list(folders.values()), out / "ppdata", args.cocopp_option)
            print(f"cocopp's output: {out / 'ppdata' / 'index.html'}")
        from metaopt.analysis.bbob import reference_table, table_markdown

        table = reference_table(folders)
        write_atomic(out / "reference.csv", table.to_csv(index=False))
        text = "# bbob against best-2009 (cocopp's data)\n\n" + table_markdown(table)
        write_atomic(out / "reference.md", text)
        print(f"reference table: {out / 'reference.md'}")
    except MetaoptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
