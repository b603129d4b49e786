"""The ``sphsw`` command: ``run`` a case, ``list`` the bundled cases."""
from __future__ import annotations

import argparse
import sys

from . import cases


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        sys.stderr.write(f"sphsw: {message}\n")
        raise SystemExit(2)


def _fail(message: str) -> int:
    sys.stderr.write(f"sphsw: {message}\n")
    return 2


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def _nonnegative_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sphsw", description="Well-balanced SPH–FV shallow water on Taichi.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    run = sub.add_parser("run", help="run a case file and write <case>.npz and <case>.json")
    run.add_argument("case", help="a case file, or the name of a bundled case")
    run.add_argument("--n", type=_positive_int, help="number of particles (default: the case's)")
    run.add_argument("--t-end", type=_nonnegative_float, help="final time (default: the case's)")
    run.add_argument("--out", default="out", help="output folder (default: out)")
    run.set_defaults(func=cmd_run)
    sub.add_parser("list", help="list the bundled cases").set_defaults(func=cmd_list)
    return parser


def cmd_list(_args) -> int:
    for path in cases.bundled():
        try:
            print(f"{path.stem:28s} {cases.load(path).description}")
        except cases.CaseError as exc:
            print(f"{path.stem:28s} (invalid: {exc})")
    return 0


def cmd_run(args) -> int:
    from . import runner
    try:
        case = cases.load(cases.find(args.case))
        results = runner.run_case(case, n=args.n, t_end=args.t_end)
        npz, js = runner.save_results(results, args.out)
    except (ValueError, OSError, FloatingPointError) as exc:
        return _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    err = results["errors"][-1] if results["errors"] else None
    line = (f"{case.name}: n={results['n']} t={results['snapshots'][-1]['t']:g} "
            f"steps={results['steps']} wall={results['wall_time_s']:.2f}s "
            f"mass drift={results['mass_drift']:.2e}")
    if err:
        line += f" L1(h)={err['L1']:.3e} Linf(h)={err['Linf']:.3e}"
    print(line)
    print(f"wrote {npz} and {js}")
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.command is None:
        return _fail("a command is required: run, list (see sphsw --help)")
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
