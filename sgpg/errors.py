"""Exceptions raised by the library. The CLI turns any `SgpgError` into one readable line."""


class SgpgError(Exception):
    """Base class of every error the library raises on bad input or an impossible request."""


class InputError(SgpgError, ValueError):
    """A file, parameter or scene that cannot be used as given."""


class PlanningError(SgpgError):
    """Planning cannot produce a usable result (e.g. nothing placeable)."""
