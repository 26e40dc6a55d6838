"""`ibismc-synth`: the command line.

Exit status: 0 ok, 1 internal error, 2 invalid model file,
3 regular form or assumption fails, 4 certificate fails.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from . import __version__
from .errors import IbismcError, ModelError

EXIT_INTERNAL = 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ibismc-synth",
        description="Derive, certify and write the integral backstepping integral sliding mode "
                    "controller (IBISMC) of a 2-DOF underactuated model.",
        epilog="Exit status: 0 ok, 1 internal error, 2 invalid model file, "
               "3 regular form or assumption fails, 4 certificate fails.")
    p.add_argument("model", help="model file (YAML), e.g. examples/cart_pendulum.yaml")
    p.add_argument("-o", "--outdir", default="generated",
                   help="output folder; results go to OUTDIR/<name>/ (default: ./generated)")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("--no-simulate", action="store_true", help="skip the closed-loop simulation and report")
    p.add_argument("--version", action="version", version=f"ibismc-synth {__version__}")
    return p


class _Reporter:
    """Progress on stderr, one line per stage, with the time the previous stage took."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.start = time.perf_counter()

    def __call__(self, stage: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.start:6.2f} s] {stage} ...", file=sys.stderr, flush=True)

    def info(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from .model import load_model
    from .report import write_synthesis
    from .synthesis import synthesize

    report = _Reporter(args.quiet)
    report("reading model")
    model = load_model(args.model)
    synthesis = synthesize(model, progress=report)
    report("writing")
    folder = write_synthesis(synthesis, args.outdir)
    for r in synthesis.assumptions:
        report.info(f"  {r.id} {r.status}: {r.detail}")
    proved = sum(c.holds for c in synthesis.certificate)
    report.info(f"  certificate: {proved}/{len(synthesis.certificate)} identities hold")
    report.info(f"wrote {folder}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return run(args)
    except ModelError as err:
        for problem in err.problems:
            print(problem, file=sys.stderr)
        return err.exit_status
    except IbismcError as err:
        print(f"{args.model}: {err}", file=sys.stderr)
        return err.exit_status
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # noqa: BLE001 -- an internal error is reported, not dumped
        print(f"ibismc-synth: internal error: {type(err).__name__}: {err}\n"
              "please report this with the model file", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
