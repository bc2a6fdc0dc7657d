"""The one base class of errors a user can cause and fix.

It lives in the lowest layer so that every package (scenes, detectors,
harness, eval) can raise its own kind; the CLI prints any of them as one
message and exits with code 2.
"""

__all__ = ["UserError"]


class UserError(Exception):
    """An error the user can fix (a bad name, file, folder or setting); printed as one line."""
