"""The project's exceptions: every user mistake is one of these, with a one-line message."""

import sys


class BeexpError(ValueError):
    """Bad input to beexp: the message names the bad value and what is allowed."""


class MapError(BeexpError):
    """A map file or ground-truth grid that cannot be used."""


def report(message, program: str = "beexp") -> int:
    """Print ``<program>: error: <message>`` as one line on stderr; returns exit status 2."""
    print(f"{program}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2


def os_error_text(exc: OSError) -> str:
    """One line for a file that could not be read or written (a full disk, a read-only
    folder): ``[PATH: ]<reason>[ (<errno name>)]``, e.g. ``runs/x: No space left on device
    (ENOSPC)``."""
    import errno

    reason = exc.strerror or str(exc) or type(exc).__name__
    code = errno.errorcode.get(exc.errno, "") if exc.errno else ""
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{reason}{f' ({code})' if code else ''}"
