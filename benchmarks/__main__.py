"""``python -m benchmarks [--json] [--quick]``: QP, closed-loop and throughput timings.

Figures are printed, never asserted. See :mod:`benchmarks.closed_loop` for what is measured.
"""

from __future__ import annotations

import argparse
import json
import sys

from edsr.outputs import json_safe

from .closed_loop import run_all


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks; one JSON object on stdout with ``--json``, a table otherwise."""
    ap = argparse.ArgumentParser(
        prog="python -m benchmarks",
        description="QP, closed-loop and throughput timings of the fast path beside the "
        "reference path, printed, never asserted; what is measured: benchmarks/closed_loop.py "
        "and docs/PERFORMANCE.md.")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--quick", action="store_true",
                    help="fewer seeds and repeats (a smoke run, not for the record)")
    args = ap.parse_args(argv)
    out = run_all(quick=args.quick, log=lambda msg: print(msg, file=sys.stderr, flush=True))
    # NaN and +-inf as null (a NaN min barrier of a 0/0 ellipse, say): json.dumps wrote NaN
    # and Infinity, which is no JSON; allow_nan=False holds it
    out = json_safe(out)
    print(json.dumps(out, allow_nan=False) if args.json
          else json.dumps(out, indent=2, allow_nan=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
