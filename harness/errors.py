"""Errors a user can fix: the CLI prints them as one line and exits with code 2 (see :mod:`scenes.errors`)."""

from scenes.errors import UserError

__all__ = ["UserError"]
