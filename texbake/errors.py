"""The one exception family of texbake.

The CLI maps these to exit codes: `ConfigError` (and every usage mistake) is
2, every other `TexbakeError` is 1. Messages are one line and name the file,
key or value at fault.
"""

from __future__ import annotations


class TexbakeError(Exception):
    """Base of every error texbake raises on purpose."""

    exit_code = 1


MAX_REPORTED = 20
"""Problems of one config reported at once (the rest are counted)."""


class ConfigError(TexbakeError):
    """A config file or command-line value is invalid (exit code 2).

    Attributes
    ----------
    problems : list of str
        Every problem found, each one line naming its file:line:column and key (at most MAX_REPORTED);
        the message is the first, with how many more there are.
    """

    exit_code = 2

    def __init__(self, message: str, problems: list[str] | None = None, total: int | None = None) -> None:
        problems = list(problems or [message])[:MAX_REPORTED]
        total = max(total or len(problems), len(problems))
        more = f" (and {total - 1} more)" if total > 1 and message == problems[0] else ""
        super().__init__(message + more)
        self.problems = problems
        self.total = total


class InputError(TexbakeError):
    """An input file (mesh, image) cannot be used as it is."""


class JobError(TexbakeError):
    """A job failed while running (a native engine failed, a write failed)."""


class UnwrapError(JobError):
    """UV unwrapping failed, including a crash of the native unwrapper."""
