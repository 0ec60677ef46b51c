"""Command-line front end: ``analyzer sweep|resonances|export-spice|build|modes|response|forced|report|study``.

This is the only place where exceptions become messages. Library errors
(:class:`~analyzer.errors.AnalyzerError`) print as ``FILE:LINE: what is wrong`` on
stderr with exit status 2; so do an operating-system error and running out of memory,
naming the command's input file. Every command writes its outputs through one
:class:`~analyzer.output.files.Outputs` (:class:`.common.CommandIO`): all of them, only
after every computation succeeded, or none.

Heavy modules (numpy, scipy, networkx, matplotlib) are imported inside the
command functions so that ``analyzer --help`` and error paths start fast.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from typing import Callable, Sequence

from ..errors import AnalyzerError, AnalyzerWarning
from . import forced_commands, model_commands, netlist_commands, study_commands
from .common import EXIT_USAGE, located, one_line, paths_of


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own exit status is already 2
        # one line, like every other error (the usage is one --help away)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``analyzer`` argument parser: one subcommand per command, each module adding its own."""
    p = _Parser(prog="analyzer", description="Network-analyzer emulator for beam / sprung-mass vibration.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    netlist_commands.add_parsers(sub)
    model_commands.add_parsers(sub)
    forced_commands.add_parsers(sub)
    study_commands.add_parsers(sub)
    return p


def _show_warning(args, fallback: Callable) -> Callable:
    """The library's warnings (:class:`AnalyzerWarning`) as one line on stderr,
    ``FILE:LINE: warning: message`` (the input file when the warning names no file of
    its own); any other warning as Python shows it."""
    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, AnalyzerWarning):
            return fallback(message, category, filename, lineno, file, line)
        if str(filename).endswith(".py") or not filename:
            where = getattr(args, "model", None) or getattr(args, "netlist", None) or "analyzer"
        else:
            where = f"{filename}:{lineno}" if lineno else str(filename)
        print(f"{where}: warning: {message}", file=sys.stderr if file is None else file)
    return show


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable = args.func
    try:
        with warnings.catch_warnings():
            # numpy's floating-point RuntimeWarnings are not messages for a user: the
            # library checks its results and reports what matters in its own words
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = _show_warning(args, warnings.showwarning)
            func(args)
    except AnalyzerError as exc:
        print(located(_in_model_terms(exc, args), args), file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # e.g. `analyzer sweep deck.cir | head` (stdout itself is checked)
        sys.stderr.close()
        return 0
    except OSError as exc:  # (the outputs and inputs have their own messages: this is a last resort)
        name = exc.filename if exc.filename is not None else _source(args)
        print(one_line(f"{name}: {exc.strerror or exc}", paths_of(args)), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except MemoryError:
        # (a numpy allocation names its size; Python's own MemoryError says nothing)
        print(one_line(f"{_source(args)}: out of memory: this input needs more memory than the "
                       "process may use", paths_of(args)), file=sys.stderr)
        return EXIT_USAGE
    return 0


def _in_model_terms(exc: AnalyzerError, args) -> AnalyzerError:
    """A circuit-core error met while solving a model's analog, naming the model's keys
    and stations instead of the compiled circuit's elements and nodes (``Rd0``, ``v2``)."""
    from ..errors import NetlistError, SingularCircuitError, TopologyError

    if not (getattr(args, "model", None) or getattr(args, "models", None)) or not isinstance(
            exc, (NetlistError, SingularCircuitError, TopologyError)):
        return exc
    from ..mechanics.compile import in_model_terms

    return type(exc)(f"the model's analog circuit: {in_model_terms(exc.message)}", exc.location)


def _source(args) -> str:
    """The command's input file (for a message that has no place of its own)."""
    models = getattr(args, "models", None)
    return (getattr(args, "model", None) or getattr(args, "netlist", None)
            or (models[0] if models else None) or args.command)


def run() -> int:
    """The console entry point: :func:`main`, then the process ends.

    ``gc.freeze()`` moves every live object out of the cyclic collector's reach, so the
    interpreter's shutdown does not traverse them all once more (about 45 ms with
    scipy loaded, a tenth of a short command). Only here, never in :func:`main`, which
    may be called in-process (tests) where frozen objects would never be freed.
    """
    import gc

    rc = main()
    gc.freeze()
    return rc


if __name__ == "__main__":
    sys.exit(run())
