"""The project's exceptions: every user mistake is one of these, with a one-line message."""


class BeexpError(ValueError):
    """Bad input to beexp: the message names the bad value and what is allowed."""


class MapError(BeexpError):
    """A map file or ground-truth grid that cannot be used."""
