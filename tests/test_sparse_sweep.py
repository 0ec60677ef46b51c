"""The planned sparse sweep (analysis/sparse_sweep.py, issue 16) against an independent
dense solve of the same MNA system, on random R/L/C/K/V/I/E/F/G/H networks, lossless and
lossy, and its fallbacks (partial pivoting, threads, every order)."""
from __future__ import annotations

import numpy as np
import pytest

import analyzer.analysis.sparse_sweep as fastsweep
from analyzer.analysis.mna import MnaSystem
from analyzer.analysis.sparse_sweep import SweepPlan, SweepStats, condense_branches, real_form_signs, solve_sweep
from analyzer.circuit.netlist import parse


def random_deck(rng: np.random.Generator, n: int, lossless: bool, active: bool) -> str:
    """A connected random network of n nodes; lossless: L, C, K, I only (+ E/F if active)."""
    lines = ["random deck"]
    nodes = [f"n{i}" for i in range(n)]
    k = 0
    inductors = []
    def two(kind, a, b):
        nonlocal k
        k += 1
        s = 10 ** rng.uniform(-0.5, 0.5)
        val = {"R": 100 * s, "L": 1e-3 * s, "C": 1e-6 * s}[kind]
        lines.append(f"{kind}{k} {a} {b} {val!r}")
        if kind == "L":
            inductors.append(f"L{k}")
    kinds = ["L", "C"] if lossless else ["R", "L", "C"]
    for i in range(1, n):  # spanning tree
        two(rng.choice(kinds), nodes[i], nodes[rng.integers(0, i)])
    for i in range(n):
        two("C", nodes[i], "0")
        if not lossless and rng.random() < 0.3:
            two("R", nodes[i], "0")
    for _ in range(n):  # extra random branches
        a, b = rng.choice(n, 2, replace=False)
        two(rng.choice(kinds), nodes[a], nodes[b])
    if len(inductors) >= 2 and rng.random() < 0.7:
        l1, l2 = rng.choice(inductors, 2, replace=False)
        lines.append(f"K1 {l1} {l2} {rng.uniform(0.1, 0.8)!r}")
    lines.append(f"I1 0 {nodes[0]} AC 1")
    if active:
        a, b, c, d = rng.choice(n, 4, replace=False)
        lines.append(f"Vs {nodes[c]} x1 0")
        lines.append(f"Rx x1 0 50")
        lines.append(f"E1 {nodes[a]} e1 {nodes[b]} 0 {rng.uniform(0.2, 2)!r}")
        lines.append(f"Re e1 0 1k")
        lines.append(f"F1 {nodes[d]} 0 Vs {rng.uniform(0.2, 2)!r}")
        if not lossless:
            lines.append(f"G1 {nodes[b]} 0 {nodes[a]} 0 {rng.uniform(1e-3, 1e-2)!r}")
            lines.append(f"H1 h1 0 Vs {rng.uniform(1, 50)!r}")
            lines.append(f"Rh h1 {nodes[c]} 100")
    lines.append(".end")
    return "\n".join(lines) + "\n"


def dense_reference(system: MnaSystem, omega: np.ndarray) -> np.ndarray:
    Gd, Cd = system.G.toarray(), system.C.toarray()
    return np.array([np.linalg.solve(Gd + 1j * w * Cd, system.b) for w in omega])


def check_against_dense(text: str, omega: np.ndarray, tol: float = 1e-9, **kw) -> SweepStats:
    system = MnaSystem.assemble(parse(text))
    rows = np.arange(min(system.size, 6))
    ref = dense_reference(system, omega)[:, rows]
    st = SweepStats()
    got = solve_sweep(system.G, system.C, system.b, omega, rows, stats=st, **kw)
    assert got.shape == (omega.size, rows.size)
    # well-conditioned points only: the dense solve is the reference there
    Gd, Cd = system.G.toarray(), system.C.toarray()
    cond = np.array([np.linalg.cond(Gd + 1j * w * Cd) for w in omega])
    ok = cond < 1e8
    assert ok.sum() >= omega.size // 2
    err = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert err[ok].max() < tol, (err[ok].max(), st)
    return st


OMEGA = 2 * np.pi * np.geomspace(5.0, 2e5, 23)


@pytest.mark.parametrize("seed", range(6))
def test_lossy_random_networks(seed):
    rng = np.random.default_rng(seed)
    st = check_against_dense(random_deck(rng, 25, lossless=False, active=False), OMEGA)
    assert not st.real


@pytest.mark.parametrize("seed", range(6))
def test_lossless_random_networks_take_the_real_form(seed):
    rng = np.random.default_rng(100 + seed)
    st = check_against_dense(random_deck(rng, 25, lossless=True, active=False), OMEGA)
    assert st.real
    assert st.condensed


@pytest.mark.parametrize("seed", range(4))
def test_active_networks_with_e_f_g_h(seed):
    rng = np.random.default_rng(200 + seed)
    check_against_dense(random_deck(rng, 20, lossless=False, active=True), OMEGA)


@pytest.mark.parametrize("seed", range(4))
def test_lossless_with_e_and_f_keeps_a_real_form(seed):
    rng = np.random.default_rng(300 + seed)
    text = random_deck(rng, 20, lossless=True, active=True).replace("Rx x1 0 50\n", "Cx x1 0 1e-6\n").replace(
        "Re e1 0 1k\n", "Le e1 0 1e-3\n")
    st = check_against_dense(text, OMEGA)
    assert st.real


@pytest.mark.parametrize("condense", [True, False])
@pytest.mark.parametrize("order", ["mmd", "colamd", "natural"])
def test_every_order_and_condensation_agree(order, condense):
    rng = np.random.default_rng(7)
    check_against_dense(random_deck(rng, 30, lossless=False, active=True), OMEGA, order=order, condense=condense)


def test_real_form_refused_with_a_resistor():
    system = MnaSystem.assemble(parse("t\nI1 0 a AC 1\nR1 a 0 1k\nC1 a 0 1u\nL1 a 0 1m\n.end\n"))
    assert real_form_signs(system.G, system.C) is None
    system = MnaSystem.assemble(parse("t\nI1 0 a AC 1\nC1 a 0 1u\nL1 a b 1m\nC2 b 0 1u\n.end\n"))
    kept, current = real_form_signs(system.G, system.C)
    # Ds·(G + jωC)·D is real: check the matrix itself at one ω
    A = (system.G + 1j * 777.0 * system.C).toarray()
    Ds, D = np.where(kept, 1.0, -1j), np.where(current, 1.0, 1j)
    assert np.abs((Ds[:, None] * A * D[None, :]).imag).max() == 0


def test_condensation_is_exact_nodal_analysis():
    # two nodes joined by L, each with C to ground: nodal admittance by hand
    text = "t\nI1 0 a AC 1\nC1 a 0 1u\nL1 a b 1m\nC2 b 0 2u\nR2 b 0 50\n.end\n"
    system = MnaSystem.assemble(parse(text))
    rows = np.array([system.index("a"), system.index("b")])
    Gv, Cv, Gam, bv, keep = condense_branches(system.G, system.C, system.b, rows)
    assert keep.size == 2
    w = 2 * np.pi * 3000.0
    Y = (Gv + 1j * w * Cv + (1j / w) * Gam).toarray()
    yl = 1 / (1j * w * 1e-3)
    expect = np.array([[1j * w * 1e-6 + yl, -yl], [-yl, 1j * w * 2e-6 + 1 / 50 + yl]])
    order = np.argsort(keep)
    assert np.allclose(Y[np.ix_(order, order)], expect, rtol=1e-14, atol=0)


def test_partial_pivoting_fallback(monkeypatch):
    # a negative backward-error tolerance cannot be met: every point must be repivoted,
    # and the answer must still be right
    monkeypatch.setattr(fastsweep, "REPIVOT_BERR", -1.0)
    rng = np.random.default_rng(11)
    st = check_against_dense(random_deck(rng, 15, lossless=False, active=True), OMEGA)
    assert st.repivoted == OMEGA.size


def test_threads_give_the_same_answer(monkeypatch):
    monkeypatch.setattr(fastsweep, "THREAD_MIN_WORK", 0)
    rng = np.random.default_rng(12)
    system = MnaSystem.assemble(parse(random_deck(rng, 30, lossless=False, active=False)))
    rows = np.arange(5)
    one = solve_sweep(system.G, system.C, system.b, OMEGA, rows, threads=1)
    st = SweepStats()
    two = solve_sweep(system.G, system.C, system.b, OMEGA, rows, threads=2, stats=st)
    assert st.threads == 2
    assert np.array_equal(one, two)


def test_singular_matrix_raises():
    """Two 0 V sources in parallel: their branch-current columns are equal, the matrix is
    singular at every frequency, in the symmetric mode and with partial pivoting."""
    from analyzer.errors import SingularCircuitError

    system = MnaSystem.assemble(parse("t\nI1 0 a AC 1\nR1 a 0 1k\nV1 b 0 0\nV2 b 0 0\nR2 b a 1k\n"
                                      "C1 a 0 1u\n.end\n"))
    with pytest.raises(SingularCircuitError, match="singular"):
        SweepPlan(system.G, system.C, system.b, np.array([0])).solve(2 * np.pi * np.array([50.0, 500.0]))


def test_backward_error_is_recorded_and_at_rounding_level():
    rng = np.random.default_rng(21)
    system = MnaSystem.assemble(parse(random_deck(rng, 30, lossless=False, active=True)))
    st = SweepStats()
    solve_sweep(system.G, system.C, system.b, OMEGA, np.arange(4), stats=st)
    assert st.point_errors.shape == (OMEGA.size,)
    assert 0 < st.backward_error == st.point_errors.max() <= fastsweep.REPIVOT_BERR
    doc = st.as_dict()
    assert doc["backward_error"] == st.backward_error and doc["points"] == OMEGA.size


# ---- through MnaSystem.solve and sweep_voltages ---------------------------------------------
def grid_deck(n: int, lossy: bool) -> str:
    """n × n grid: L (lossy: 1 Ω + L) between neighbours, C (lossy: ∥ 10 kΩ) to ground."""
    out = ["grid"]
    k = 0
    for i in range(n):
        for j in range(n):
            out.append(f"C{i}_{j} n{i}_{j} 0 1e-6")
            if lossy:
                out.append(f"RG{i}_{j} n{i}_{j} 0 1e4")
            for di, dj in ((0, 1), (1, 0)):
                if i + di < n and j + dj < n:
                    k += 1
                    a, b = f"n{i}_{j}", f"n{i + di}_{j + dj}"
                    if lossy:
                        out += [f"RS{k} {a} m{k} 1", f"L{k} m{k} {b} 1e-3"]
                    else:
                        out.append(f"L{k} {a} {b} 1e-3")
    out += ["I1 0 n0_0 AC 1", ".end"]
    return "\n".join(out) + "\n"


def oettli_prager(system: MnaSystem, omega: float, x: np.ndarray) -> float:
    A = system.G.toarray() + 1j * omega * system.C.toarray()
    r = np.abs(system.b - A @ x)
    return float(np.max(r / (np.abs(A) @ np.abs(x) + np.abs(system.b))))


@pytest.mark.parametrize("size", [4, 9])  # 16 + 24 = 40 unknowns: dense LU; 81 + 144 = 225: the plan
def test_mna_solve_reports_the_backward_error_of_its_solution(size):
    system = MnaSystem.assemble(parse(grid_deck(size, lossy=False)))
    assert (system.size <= 48) == (size == 4)
    omega = 2 * np.pi * np.array([10.0, 3e3, 7.7e3, 2e4])
    st = SweepStats()
    x = system.solve(omega, stats=st)
    assert st.method == ("dense" if size == 4 else "sparse-plan")
    ours = np.array([oettli_prager(system, w, xk) for w, xk in zip(omega, x)])
    assert np.all(ours <= 1e-15) and np.all(st.point_errors <= 1e-15)
    assert st.backward_error == st.point_errors.max()


def test_lossless_grid_takes_the_plan_and_agrees_with_the_reciprocal_form():
    """A 12 × 12 LC grid: the reciprocal form's H(ω) has half-bandwidth ~12 (not a
    ladder), so sweep_voltages takes the planned path — real form, inductor branches
    condensed — and it agrees with the form's own direct solves of H(ω)."""
    from analyzer.analysis.reciprocal import reciprocal_form
    from analyzer.analysis.sweep import LADDER_BAND, sweep_voltages

    c = parse(grid_deck(12, lossy=False))
    form = reciprocal_form(c)
    assert form._hbw > LADDER_BAND
    f = np.geomspace(30.0, 2e4, 37)
    probes = ["n0_0", "n6_4", "n11_11", "0"]
    st = SweepStats()
    v = sweep_voltages(c, f, probes, stats=st)
    assert st.method == "sparse-plan" and st.real and st.condensed and st.n == 144
    ref = form.sweep(f, probes, method="direct")
    err = np.abs(v - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert err.max() < 1e-9
    assert np.all(v[:, 3] == 0)


def test_lossy_grid_with_a_dc_point_against_dense():
    system = MnaSystem.assemble(parse(grid_deck(7, lossy=True)))
    rows = np.array([system.index("n0_0"), system.index("n3_5")])
    omega = 2 * np.pi * np.array([0.0, 50.0, 5e3])
    st = SweepStats()
    got = system.solve(omega, rows=rows, stats=st)
    Gd, Cd = system.G.toarray(), system.C.toarray()
    ref = np.array([np.linalg.solve(Gd + 1j * w * Cd, system.b)[rows] for w in omega])
    np.testing.assert_allclose(got, ref, rtol=1e-11)
    assert st.point_errors.shape == (3,) and st.backward_error <= 1e-15
