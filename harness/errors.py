"""Errors a user can fix: the CLI prints them as one line and exits with code 2."""

__all__ = ["UserError"]


class UserError(Exception):
    """An error the user can fix; printed as one line."""
