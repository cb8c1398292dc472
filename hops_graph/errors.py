"""Errors that name the contract that was broken.

Every fault in a capture, a config or a request is raised as a subclass of
:class:`HopsError`. Its message names the file, the key and the first bad frame, so
that the CLI can print it on one line and exit nonzero without a traceback.
"""
from __future__ import annotations

from pathlib import Path


def printable(text: str) -> str:
    """``text`` with every non-printable character (control characters, lone surrogates) written
    as its escape (``\\x02``), so that a message is always one clean line on a terminal."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape", "backslashreplace").decode("ascii")
                   for c in text)


def one_line(e: BaseException, width: int = 160) -> str:
    """The message of an unexpected exception on one line, at most ``width`` characters (its
    type's name when it has no message), for embedding in a HopsError."""
    msg = " ".join(str(e).split()) or type(e).__name__
    return msg if len(msg) <= width else msg[:width - 3] + "..."


class HopsError(Exception):
    """Base class of every error the project raises on purpose (printed as one clean line)."""

    def __str__(self) -> str:
        return printable(super().__str__())


class CaptureError(HopsError):
    """A capture folder breaks the format contract.

    Attributes are kept separately so that tests and tools can inspect them.
    """

    def __init__(self, file: str | Path, message: str, key: str | None = None,
                 frame: int | None = None):
        self.file = str(file)
        self.key = key
        self.frame = frame
        self.detail = message
        parts = [self.file]
        if key is not None:
            parts.append(f"key '{key}'")
        if frame is not None:
            parts.append(f"frame {frame}")
        super().__init__(": ".join(parts) + ": " + message)


class ConfigError(HopsError):
    """A configuration value is unknown, of the wrong type or out of range."""


class SolverError(HopsError):
    """A solver cannot run on this capture with this configuration (says why)."""
