"""Running out of memory is a message, not a traceback (issue 15: the 1,000,000-element
ladder under a memory limit ended in a MemoryError traceback)."""
from __future__ import annotations

import subprocess
import sys
import textwrap


def test_out_of_memory_is_one_line_and_exit_2(tmp_path):
    deck = tmp_path / "big.cir"
    deck.write_text("big\nI1 0 a AC 1\nR1 a 0 1\nC1 a 0 1u\n")
    # the allocation fails inside the library, as it does under `ulimit -v`
    script = textwrap.dedent(f"""
        import sys
        import analyzer.analysis.sweep as sw
        def boom(*a, **k):
            raise MemoryError()
        sw.sweep_voltages = boom
        from analyzer.cli import main
        sys.exit(main(["sweep", {str(deck)!r}, "--start", "1", "--stop", "2"]))
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == f"{deck}: out of memory: this input needs more memory than the process may use\n"
