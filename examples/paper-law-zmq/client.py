"""The paper's law served to the testbed over ZeroMQ: a controller in its own process.

    python examples/paper-law-zmq/client.py [ENDPOINT] [--forever]

ENDPOINT is what the testbed binds (default: $ASC_TESTBED_ENDPOINT, which a launched client
is given, else tcp://127.0.0.1:5555). The law is examples/paper-law-python/paper_law.py
(class PaperLaw, the paper's section 7 in numpy), imported from its folder; the lockstep,
the messages and the error replies are asc_testbed.zmq_client.serve's. --forever serves run
after run (a sweep against one client started by hand); without it the client ends with the
run.

Started by the testbed itself with scenario.toml beside this file ("launch"), or by hand:

    python examples/paper-law-zmq/client.py tcp://127.0.0.1:5555 &
    asc-testbed run examples/paper-law-zmq/scenario.toml \\
        --set control.controller=tcp://127.0.0.1:5555 --set control.params.launch=[] --out DIR
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "paper-law-python"))

from paper_law import PaperLaw  # noqa: E402  (examples/paper-law-python/paper_law.py)

from asc_testbed.zmq_client import serve  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="the paper's law as a ZeroMQ client")
    p.add_argument("endpoint", nargs="?",
                   default=os.environ.get("ASC_TESTBED_ENDPOINT", "tcp://127.0.0.1:5555"))
    p.add_argument("--forever", action="store_true", help="serve run after run")
    args = p.parse_args(argv)
    serve(args.endpoint, PaperLaw, once=not args.forever)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
