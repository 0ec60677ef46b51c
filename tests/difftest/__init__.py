"""Differential testing of the circuit core (issue 17).

- :mod:`.adapter` — the only place that imports the package (re-point it after a move);
- :mod:`.generator` — seeded random linear decks of every element kind, with the
  generator's own flattened element list (so the oracle never reads the package's parse);
- :mod:`.oracle` — an independent dense MNA solver (numpy only), natural frequencies
  refined to 40 digits (mpmath, a test-only dependency; skipped where it is missing);
- :mod:`.run` — compare the package with the oracle (and ngspice where installed) on a
  sample of decks and collect per-category statistics; ``python -m difftest.run`` from
  ``tests/`` runs a large sample (see its ``--help``).
"""
