"""The `homeo` command line: parse, then call one function. User mistakes (`HomeoError`)
are printed as one line on stderr with exit status 2."""

import argparse
import sys

from homeo.errors import HomeoError


def _gradcheck(args):
    from homeo.gradcheck import format_table, gradcheck

    rows = gradcheck(seed=args.seed)
    print(format_table(rows))
    worst = max(max(r.closed_vs_casadi, r.closed_vs_fd, r.regularised_vs_casadi) for r in rows)
    print(f"worst relative error {worst:.2e} ({'ok' if worst <= 1e-8 else 'FAILED'}: tolerance 1e-8)")
    return 0 if worst <= 1e-8 else 1


def _demo(args):
    from sim.lag_demo import run_lag_demo

    path = run_lag_demo(args.out)
    print(f"demo: homeokinetic controller on a 4-joint lag plant; figure written to {path}")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(prog="homeo", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("gradcheck", help="verify the homeokinetic gradient (closed form, CasADi, FD)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_gradcheck)

    p = sub.add_parser("demo", help="run the main demonstration")
    p.add_argument("--out", default="runs/demo")
    p.set_defaults(func=_demo)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except HomeoError as e:
        print(f"homeo {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
