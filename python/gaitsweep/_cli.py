"""The ``gaitsweep`` command of the wheel: the command line itself (the
compiled module runs the Rust command line on ``sys.argv``), so that its
flags, output, messages and exit codes are the binary's."""

from __future__ import annotations

import signal
import sys

from . import _gaitsweep


def main() -> None:
    # As in the binary, Ctrl-C ends the command (exit by SIGINT), and while
    # a sweep runs the command's own handler stops it cleanly (exit 130,
    # resumable): not Python's KeyboardInterrupt, which would wait for the
    # compiled code to return.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    sys.exit(_gaitsweep.main(sys.argv))
