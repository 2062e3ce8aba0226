"""Issue 27's hand run: interrupts at random instants of every command, over a previous result.

    python tests/interrupt_campaign.py [--runs 20] [--seed 0] [--within S] [--only NAME ...]

For each case of ``tests/test_interrupt_commands.py`` (the same previous results and runs),
sends ``--runs`` signals at instants uniform over one uninterrupted run's duration (or over
the first ``--within`` seconds: issue 28's start-up interrupts, ``--within 3``),
alternating SIGINT and SIGTERM, and prints per command how many runs were interrupted, how
many finished first, how many printed a traceback, how many previous results changed and how
many temporaries and processes were left (the last four must be 0).  The program is the
console script next to the interpreter (``test_interrupt_commands.PROGRAM``).  Not
collected by pytest (no ``test_``).
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import sys
import tempfile
from collections import Counter
from pathlib import Path

from test_interrupt_commands import CASES, baseline, interrupt

DEFAULT = ["simulate-full", "simulate-kinematic", "simulate-reduced", "solve", "sweep-serial",
           "geometry", "controllability"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--within", type=float, metavar="S",
                        help="instants uniform over the first S seconds, not the run's time")
    parser.add_argument("--only", nargs="*", choices=sorted(CASES), default=DEFAULT)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    os.environ.setdefault("ROLLERBLADER_COMPILE", "never")
    rows, bad = [], 0
    with tempfile.TemporaryDirectory(prefix="interrupt-campaign-") as root:
        os.environ.setdefault("ROLLERBLADER_CACHE", str(Path(root) / "cache"))
        for name in args.only:
            case, directory = CASES[name], Path(root) / name
            base = baseline(case, directory)
            counts = dict(interrupted=0, early=0, finished=0, other=0, tracebacks=0,
                          changed=0, temporaries=0, processes=0)
            codes = Counter()
            for k in range(args.runs):
                signum = (signal.SIGINT, signal.SIGTERM)[k % 2]
                at = rng.uniform(0.0, args.within or base.duration)
                got = interrupt(case, directory, base, at, signum)
                codes[got.code] += 1
                if "Traceback" in got.stderr:
                    counts["tracebacks"] += 1
                    print(f"  {name}: traceback, exit {got.code}, "
                          f"{signal.Signals(signum).name} at {at:.3f} s: "
                          f"{got.stderr.strip()[-200:]!r}", file=sys.stderr)
                if got.code in (128 + signum, -signum):
                    # -signum: killed before the handlers were installed (interpreter
                    # start-up); a shell reports it as 128 + signum too
                    counts["interrupted" if got.code > 0 else "early"] += 1
                    counts["changed"] += got.changed is not None
                elif got.code == 0:
                    counts["finished"] += 1
                else:
                    counts["other"] += 1
                    print(f"  {name}: exit {got.code} at {at:.2f} s: "
                          f"{got.stderr.strip()[-300:]}", file=sys.stderr)
                if got.changed and got.code != 0:
                    print(f"  {name}: {signal.Signals(signum).name} at {at:.2f} s: "
                          f"previous result {got.changed}", file=sys.stderr)
                counts["temporaries"] += len(got.temporaries)
                counts["processes"] += len(got.children)
                for leftover in got.temporaries:  # one failure must not count twice
                    if leftover.is_dir():
                        import shutil

                        shutil.rmtree(leftover, ignore_errors=True)
                    else:
                        leftover.unlink(missing_ok=True)
            bad += counts["changed"] + counts["temporaries"] + counts["processes"] \
                + counts["other"] + counts["tracebacks"]
            rows.append((name, base.duration, counts))
            print(f"  {name} done: exit codes {dict(sorted(codes.items()))}", file=sys.stderr,
                  flush=True)
    head = (f"{'command':<20} {'run s':>6} {'runs':>5} {'interrupted':>11} {'early':>5} "
            f"{'finished':>8} {'other':>5} {'traceback':>9} {'changed':>7} {'tmp left':>8} "
            f"{'procs left':>10}")
    print(head)
    print("-" * len(head))
    for name, duration, c in rows:
        print(f"{name:<20} {duration:>6.1f} {args.runs:>5} {c['interrupted']:>11} {c['early']:>5} "
              f"{c['finished']:>8} {c['other']:>5} {c['tracebacks']:>9} {c['changed']:>7} "
              f"{c['temporaries']:>8} "
              f"{c['processes']:>10}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
