"""``synergrid cases``: list the built-in cases with their sizes."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("cases", help="list the built-in cases with their sizes")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from synergrid import cases

    rows = []
    for name in cases.names():
        info = cases.info(name)
        rows.append((name, info))
    header = f"{'case':<12} {'buses':>5} {'branches':>8} {'machines':>8} {'exciters':>8} " \
             f"{'pss':>4} {'gov':>4} {'svc':>4} {'ind':>4}  description"
    print(header)
    print("-" * len(header))
    for name, info in rows:
        print(f"{name:<12} {info['buses']:>5} {info['branches']:>8} {info['machines']:>8} "
              f"{info['exciters']:>8} {info['pss']:>4} {info['governors']:>4} {info['svc']:>4} "
              f"{info['induction']:>4}  {info['description']}")
    return 0
