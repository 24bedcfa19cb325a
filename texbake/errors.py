"""The one exception family of texbake.

The CLI maps these to exit codes: `ConfigError` (and every usage mistake) is
2, every other `TexbakeError` is 1. Messages are one line and name the file,
key or value at fault.
"""

from __future__ import annotations


class TexbakeError(Exception):
    """Base of every error texbake raises on purpose."""

    exit_code = 1


class ConfigError(TexbakeError):
    """A config file or command-line value is invalid (exit code 2)."""

    exit_code = 2


class InputError(TexbakeError):
    """An input file (mesh, image) cannot be used as it is."""


class JobError(TexbakeError):
    """A job failed while running (a native engine failed, a write failed)."""


class UnwrapError(JobError):
    """UV unwrapping failed, including a crash of the native unwrapper."""
