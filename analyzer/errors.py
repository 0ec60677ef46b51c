"""Exceptions raised by the library; the CLI turns them into ``FILE:LINE: message``."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)  # (one per parsed element: no __dict__ each)
class Location:
    """Where a piece of user input came from (1-based line number)."""

    file: str | None = None
    line: int | None = None

    def __str__(self) -> str:
        if self.file is None:
            return f"line {self.line}" if self.line is not None else ""
        return f"{self.file}:{self.line}" if self.line is not None else self.file


class AnalyzerError(Exception):
    """Base class of every error caused by user input.

    ``location`` says which file and line is at fault, when one is.
    """

    def __init__(self, message: str, location: Location | None = None):
        super().__init__(message)
        self.message = message
        self.location = location

    def __str__(self) -> str:
        loc = str(self.location) if self.location is not None else ""
        return f"{loc}: {self.message}" if loc else self.message


class NetlistError(AnalyzerError):
    """Syntax or semantic error in a netlist."""


class TopologyError(AnalyzerError):
    """A circuit whose MNA system is singular for structural reasons."""


class SingularCircuitError(AnalyzerError):
    """A circuit whose MNA matrix is numerically singular at a frequency."""


class ModelError(AnalyzerError):
    """An invalid mechanical model (TOML file or API arguments)."""


class AnalyzerWarning(UserWarning):
    """Base class of the library's warnings: input accepted, but the user must know
    something about the result (the CLI prints them as ``FILE:LINE: warning: ...``)."""
