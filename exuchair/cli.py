"""Command-line conventions shared by every exuchair command.

Bad input gives one line on stderr (``prog: error: ...``) and exit status 2, never a traceback;
Ctrl-C gives ``prog: interrupted`` and status 130. Library warnings (matplotlib, numpy, ...) are
not shown to a user unless Python's own ``-W`` option or PYTHONWARNINGS asks for them.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence

from exuchair import interrupt

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
# Errors that mean "the input cannot describe a case", reported as one line. ValueError covers
# exuchair's own input errors: fileio.FileFormatError / OutputPathError / FolderBusyError,
# params.ParameterError, size_limits.SizeLimitError and kinematics.KinematicsError derive from it
# (so this module imports none of them, nor CasADi).
INPUT_ERRORS = (ValueError, OSError)


class UsageError(Exception):
    """Bad command-line input detected after parsing."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def quiet_library_warnings() -> None:
    """Hide library warnings from a command's user, unless -W / PYTHONWARNINGS is given."""
    if not sys.warnoptions:
        warnings.simplefilter("ignore")


def run(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None,
        prog: str = "exuchair") -> int:
    """Run a command's ``main``; input errors become one line on stderr and status 2, Ctrl-C
    becomes "interrupted" and status 130, also one that CasADi swallowed (``interrupt.watched``)."""
    quiet_library_warnings()
    try:
        with interrupt.watched():
            return main(argv)
    except (UsageError, *INPUT_ERRORS) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"{prog}: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
