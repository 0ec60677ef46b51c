"""``.step`` runs: the circuit of each combination of stepped parameter values.

The deck is parsed once; each run flattens its kept statements again with the
stepped parameters fixed (:func:`analyzer.circuit.netlist.restamp`), so every element
value is re-evaluated from the parameter environment of the run, and the MNA system
is assembled from the new values. Steps on the command line (``--step``) join the
deck's: one of a parameter the deck steps too replaces that line; any other adds a
dimension after the deck's (the first ``.step`` varies fastest, see
:func:`~analyzer.circuit.netlist.steps.step_runs`).
"""
from __future__ import annotations

from typing import Collection, Iterator, Sequence

from ..circuit.builder import Circuit
from ..circuit.netlist import restamp
from ..circuit.netlist.steps import MAX_RUNS, Step, step_runs
from ..errors import NetlistError

__all__ = ["merge_steps", "step_runs_checked", "stepped_circuits"]


def merge_steps(deck: Sequence[Step], extra: Sequence[Step]) -> list[Step]:
    """The deck's steps with ``extra`` (``--step``) merged in: same parameter replaces,
    another one is appended; two ``extra`` steps of one parameter are refused."""
    by_name: dict[str, Step] = {}
    for e in extra:
        if e.name in by_name:
            raise NetlistError(f"--step: parameter {e.name!r} is stepped twice", e.location)
        by_name[e.name] = e
    out = [by_name.get(s.name, s) for s in deck]  # a replaced line keeps its place
    out += [e for e in extra if e.name not in {s.name for s in deck}]
    return out


def step_runs_checked(circuit: Circuit, steps: Sequence[Step], max_runs: int = MAX_RUNS,
                      used_elsewhere: Collection[str] = ()) -> list[dict[str, float]]:
    """The runs of ``steps`` (:func:`step_runs`), after checking that each stepped
    parameter changes the circuit (a parameter no element uses, or that the deck does
    not define with ``.param``, would give identical runs under different labels).
    ``used_elsewhere``: parameter names that something else of the run reads (a
    ``.meas`` line), exempt from the check."""
    runs = step_runs(steps, max_runs)
    for s in steps:
        values = sorted(set(s.values))
        if len(values) < 2 or s.name in used_elsewhere:
            continue
        a, b = (restamp(circuit, {s.name: v}) for v in values[:2])
        if a == b:
            raise NetlistError(f".step param {s.name}: no element value depends on {s.name!r} "
                               "(step a top-level .param that the elements use)", s.location)
    return runs


def stepped_circuits(circuit: Circuit, runs: Sequence[dict[str, float]]) -> Iterator[Circuit]:
    """The circuit of each run, in order (built one at a time)."""
    for params in runs:
        yield restamp(circuit, params) if params else circuit
