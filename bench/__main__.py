"""`python -m bench [--quick] [--only NAME…]`: run the benchmarks and print one table."""

from __future__ import annotations

import argparse
import importlib
import sys
import time

from bench.common import Row

SUITES = ("codec", "offline", "startup", "roundtrip", "latency", "simulator", "mapview", "route", "memory", "serve")


def main() -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (about a minute in all)")
    ap.add_argument("--only", nargs="*", choices=SUITES, help="run only these")
    args = ap.parse_args()
    rows: list[Row] = []
    from bench.common import compile_package

    compile_package()
    for name in args.only or SUITES:
        t0 = time.perf_counter()
        print(f"running {name}…", file=sys.stderr, flush=True)
        rows += importlib.import_module(f"bench.{name}").run(quick=args.quick)
        print(f"  {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    width = max(len(r.name) for r in rows)
    print(f"{'benchmark':<{width}}  {'value':>14}  {'unit':<12}  {'target':<26}  {'ok':<4}  same-run baseline / note")
    for r in rows:
        value = f"{r.value:,.0f}" if r.value >= 100 else f"{r.value:,.2f}"
        ok = "" if r.ok is None else ("yes" if r.ok else "NO")
        print(f"{r.name:<{width}}  {value:>14}  {r.unit:<12}  {r.target:<26}  {ok:<4}  {r.baseline}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
