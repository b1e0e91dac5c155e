"""``curvhist batch``: many parts on Dask (:func:`curvhist.batch`), a summary line at the end.

Exit codes: 0 when the batch ran (failed parts are rows of the summary, not an error), 3 with
``--stop-on-fail`` when a part failed (or, with ``--nominal``, failed its inspection), 2 bad
input or options, 130 interrupted (the summary holds what finished).
"""

from __future__ import annotations

from pathlib import Path

EXIT_OK, EXIT_PART_FAILED = 0, 3


def run_batch(args) -> int:
    from ..batching import batch

    if args.workers and args.scheduler:
        raise ValueError("--workers starts a local cluster; with --scheduler the cluster is given")
    rows = batch(
        args.inputs,
        args.output,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        nominal=args.nominal,
        tolerances=args.tolerances,
        watch=args.watch,
        max_parts=args.max_parts,
        stop_on_fail=args.stop_on_fail,
        rings=args.rings,
        html=not args.no_html,
        progress=False if args.quiet else None,
    )
    failed = sum(row["status"] == "failed" for row in rows)
    nogo = sum(row["inspection_verdict"] == "fail" for row in rows)
    if not args.quiet:
        resumed = sum(row["source"] == "resumed" for row in rows)
        inspection = f", {nogo} failed inspection" if args.nominal else ""
        print(
            f"batch     {len(rows)} parts: {len(rows) - failed} ok ({resumed} resumed), "
            f"{failed} failed{inspection}; summary in {Path(args.output) / 'summary.html'}"
        )
    stop = args.stop_on_fail and (failed or nogo)
    return EXIT_PART_FAILED if stop else EXIT_OK
