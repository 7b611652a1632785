"""The generated simulators against baselines measured in the same run.

1. generated C (RK4, h = 10 us, 1 s of engine time, n = 4) against the same
   equations written by hand in C (bench/hand_engine.c), same compiler flags;
2. generated Python (solve_ivp on the generated rhs) against the path without
   pogc: sympy `lambdify` of L^-1 (A x + B u) handed to solve_ivp, equal
   tolerances and method;
3. the batch mode (1000 parameter sets in one call) against 1000 single runs;
4. the generated C called from Python as a library (ctypes, no process, no CSV) against the lambdify +
   solve_ivp path, at equal accuracy: each at its cheapest setting (RK4 step, RK45 tolerance) whose
   error against a converged reference (DOP853 at 1e-13) is within 1e-6 of each state's range; then a
   batch of 1000 parameter sets in one C call against 1000 such baseline runs;
5. the generated C's adaptive method (Dormand-Prince 5(4)) against solve_ivp's RK45, the same pair of
   formulas, at equal tolerances, on the engine and on a stiff-ish RC ladder;
6. the generated Python's single-run RK4 in plain floats against its own batch path on a batch of one,
   on the full engine;
7. the public API (`pogc.simulate`, `pogc.simulate_batch` with target "c") against the kept library
   (`CLibrary.run_batch`, the same work) and against the baseline of part 4 at the same settings: a call
   on a kept `Model`, a call on a freshly loaded one (its simulator found in the cache by its key), and
   1000 single calls against one batch of 1000.

    python bench/simulators.py
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

import pogc
from pogc.running.simulation import C_FLAGS, CLibrary, build_c, compiler
from pogc.targets import render

ROOT = Path(__file__).resolve().parent.parent


def best_of(runs: int, action) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


def c_versus_hand(model) -> None:
    generated = build_c(model)
    with tempfile.TemporaryDirectory() as scratch:
        hand = Path(scratch) / "hand_engine"
        subprocess.run([compiler(), *C_FLAGS, "-o", str(hand), str(ROOT / "bench" / "hand_engine.c"), "-lm"],
                       check=True)
        out = Path(scratch) / "out.csv"
        run_generated = lambda: subprocess.run([str(generated), "--t-end", "1", "--dt", "1e-5", "--every", "1000000",
                                                "--csv", str(out)], check=True)
        run_hand = lambda: subprocess.run([str(hand), "1.0", "1e-5"], check=True, capture_output=True)
        t_generated, t_hand = best_of(5, run_generated), best_of(5, run_hand)
        final_generated = np.loadtxt(out, delimiter=",", skiprows=1)[-1, 1:model.space.A.rows + 2]
        final_hand = np.array(subprocess.run([str(hand), "1.0", "1e-5"], capture_output=True, text=True,
                                             check=True).stdout.split(","), dtype=float)
        agreement = np.max(np.abs(final_generated - final_hand) / np.maximum(np.abs(final_hand), 1e-300))
    print("C, RK4, h = 10 us, 1 s of engine time, n = 4 (best of 5, including process start)")
    print(f"  generated C   {t_generated:8.4f} s")
    print(f"  hand-written  {t_hand:8.4f} s")
    print(f"  ratio generated / hand-written: {t_generated / t_hand:.2f}   (final states agree to {agreement:.1e})")


def load_module(model):
    (name, text), = render(model, "python").items()
    directory = Path(tempfile.mkdtemp())
    (directory / name).write_text(text)
    spec = importlib.util.spec_from_file_location(f"bench_{model.name}", directory / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def lambdify_path(model, keep=()):
    """What a user writes without pogc: x' = L^-1 (A x + B u) as one sympy expression, lambdified.

    Parameters named in `keep` stay symbols, passed as a fourth argument (for a sweep).
    """
    kept = [q.symbol for q in model.param_records if q.name in keep]
    defaults = {k: v for k, v in model.defaults.items() if k not in kept}
    x = sp.Matrix(model.space.states)
    u = sp.Matrix(model.space.inputs)
    L = sp.Matrix(model.L)
    f = L.inv() * (model.inline(sp.Matrix(model.A)) * x + sp.Matrix(model.B) * u)
    rates = [rate for _, rate in model.space.kinematic]
    symbols = list(model.space.states) + [s for s, _ in model.space.kinematic]
    expression = (list(f) + rates)
    expression = [e.subs(defaults) for e in expression]
    if kept:
        swept = sp.lambdify([sp.Symbol("t", real=True), symbols, list(model.space.inputs), kept], expression,
                            "numpy")
        return lambda t, z, u_values, values: swept(t, z, u_values, values)
    function = sp.lambdify([sp.Symbol("t", real=True), symbols, list(model.space.inputs)], expression, "numpy")
    return lambda t, z, u_values: function(t, z, u_values)


def python_versus_lambdify(model, module) -> None:
    t_end, dt, tolerance = 0.05, 1e-3, dict(rtol=1e-8, atol=1e-8)
    p, u = module.params(), module.inputs()
    z0 = module.initial_state(p)
    grid = np.arange(0, round(t_end / dt) + 1) * dt
    naive = lambdify_path(model)
    finals = {}

    def generated(ivp_method):
        def run():
            finals[ivp_method] = module.simulate(t_end, dt, "adaptive", ivp_method=ivp_method, **tolerance)["z"][-1]
        return run

    def without_pogc():
        solution = solve_ivp(lambda t, z: naive(t, z, u), (0, t_end), z0, t_eval=grid, method="RK45", **tolerance)
        finals["lambdify"] = solution.y[:, -1]

    t_naive = best_of(3, without_pogc)
    t_default = best_of(3, generated("LSODA"))
    t_same = best_of(3, generated("RK45"))
    difference = max(np.max(np.abs(finals[k] - finals["lambdify"]) / np.maximum(np.abs(finals["lambdify"]), 1.0))
                     for k in ("LSODA", "RK45"))
    print(f"Python, solve_ivp, rtol = atol = 1e-8, {t_end} s of engine time, output every {dt} s (best of 3)")
    print(f"  without pogc: lambdify of L^-1(Ax+Bu), RK45   {t_naive:8.4f} s")
    print(f"  generated simulator, default (LSODA, odeint)  {t_default:8.4f} s   ratio {t_naive / t_default:.2f}")
    print(f"  generated simulator, same method (RK45)       {t_same:8.4f} s   ratio {t_naive / t_same:.2f}")
    print(f"  (final states agree to {difference:.1e}, relative)")


def batch_versus_single(module) -> None:
    count, t_end, dt = 1000, 0.001, 1e-5
    rng = np.random.default_rng(1)
    base = module.params()
    batch = np.repeat(base[:, None], count, axis=1)
    batch[module.PARAMS.index("R_t")] = rng.uniform(40, 240, count)
    start = time.perf_counter()
    together = module.simulate(t_end, dt, "rk4", p=batch, every=100)
    t_batch = time.perf_counter() - start
    start = time.perf_counter()
    singles = [module.simulate(t_end, dt, "rk4", p=batch[:, k], every=100)["z"][-1] for k in range(count)]
    t_single = time.perf_counter() - start
    agreement = np.max(np.abs(together["z"][-1].T - np.array(singles)))
    print(f"Python batch: {count} parameter sets, RK4, {int(t_end / dt)} steps of {dt:g} s")
    print(f"  one batched call   {t_batch:8.3f} s")
    print(f"  {count} single runs   {t_single:8.3f} s")
    print(f"  ratio single / batch: {t_single / t_batch:.1f}   (largest difference {agreement:.1e})")


def scaled_error(states: np.ndarray, reference: np.ndarray, moved: np.ndarray) -> float:
    """The largest difference at the end, relative to how far each state moves over the run."""
    return float(np.max(np.abs(states - reference) / moved))


def _sides(model):
    """The C library, the lambdified baseline, the default inputs and the initial state."""
    module = load_module(model)
    p = module.params()
    return CLibrary(model), lambdify_path(model), module.inputs(), module.initial_state(p)


def _converged(naive, u, z0, t_end: float, **options):
    """The reference: DOP853 at 1e-13 on the baseline's rhs."""
    return solve_ivp(lambda t, z: naive(t, z, u), (0, t_end), z0, method="DOP853", rtol=1e-13, atol=1e-13,
                     **options)


def c_library_versus_lambdify(model, target: float = 1e-6) -> None:
    """Work at equal accuracy: each side at its cheapest setting whose error is within `target`.

    The error is the largest difference at the end of the run against a
    converged DOP853 run (1e-13), relative to how far each state moves.  The C
    side tries RK4 steps from large to small, the baseline RK45 tolerances from
    loose to tight; both errors are printed, and the next cheaper setting's
    error to show it misses the target.
    """
    t_end = 0.05
    library, naive, u, z0 = _sides(model)
    n_z = len(z0)
    exact = _converged(naive, u, z0, t_end, dense_output=True)
    moved = np.maximum(np.ptp(exact.sol(np.linspace(0, t_end, 501)), axis=1), 1e-300)
    final = exact.y[:, -1]

    def c_error(h: float) -> float:
        rows = library.run_batch(t_end, h, "rk4", [library.defaults()], every=int(round(t_end / h)))[0]
        return scaled_error(rows[-1, 1:1 + n_z], final, moved)

    def naive_solution(rtol: float, span: float = t_end, function=None):
        rhs = function or (lambda t, z: naive(t, z, u))
        return solve_ivp(rhs, (0, span), z0, method="RK45", rtol=rtol, atol=rtol * 1e-6 * np.max(np.abs(z0)))

    steps = [2.5e-4, 1e-4, 5e-5, 2e-5, 1e-5]
    tolerances = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
    c_errors = [c_error(h) for h in steps]
    naive_errors = [scaled_error(naive_solution(r).y[:, -1], final, moved) for r in tolerances]
    k_c = next(k for k, e in enumerate(c_errors) if e <= target)
    k_n = next(k for k, e in enumerate(naive_errors) if e <= target)
    h, rtol = steps[k_c], tolerances[k_n]
    every = int(round(t_end / h))
    # the baseline keeps no energy books, so neither does the C run timed against it
    t_c = best_of(5, lambda: library.run_batch(t_end, h, "rk4", [library.defaults()], every=every, books=False))
    t_naive = best_of(3, lambda: naive_solution(rtol))
    print(f"C library from Python vs lambdify + solve_ivp RK45, {t_end} s of engine time, each at its cheapest "
          f"setting within {target:g} of each state's range (against DOP853 at 1e-13)")
    missed_c = f"h = {steps[k_c - 1]:g} gives {c_errors[k_c - 1]:.1e}" if k_c else "the largest step tried"
    missed_n = f"rtol = {tolerances[k_n - 1]:g} gives {naive_errors[k_n - 1]:.1e}" if k_n else "the loosest tried"
    print(f"  generated C through ctypes, RK4 h = {h:g}   {t_c:8.4f} s   error {c_errors[k_c]:.1e}   ({missed_c})")
    print(f"  without pogc, RK45 rtol = {rtol:g}        {t_naive:8.4f} s   error {naive_errors[k_n]:.1e}"
          f"   ({missed_n})")
    print(f"  ratio without pogc / C library: {t_naive / t_c:.1f}")
    count, t_short = 1000, 0.005
    rng = np.random.default_rng(1)
    names = [q.name for q in model.param_records]
    sets = np.repeat(library.defaults()[None, :], count, axis=0)
    sets[:, names.index("R_t")] = rng.uniform(40, 240, count)
    start = time.perf_counter()
    batch = library.run_batch(t_short, h, "rk4", sets, every=int(round(t_short / h)), books=False)
    t_batch = time.perf_counter() - start
    naive_by_param = lambdify_path(model, keep=("R_t",))
    start = time.perf_counter()
    finals = [naive_solution(rtol, t_short, lambda t, z, r=r: naive_by_param(t, z, u, [r])).y[:, -1]
              for r in sets[:, names.index("R_t")]]
    t_singles = time.perf_counter() - start
    agreement = max(scaled_error(batch[k, -1, 1:1 + n_z], finals[k], moved) for k in range(count))
    print(f"C library batch: {count} parameter sets (R_t), {t_short} s each, the same settings, the loop in C")
    print(f"  one batched call                          {t_batch:8.3f} s")
    print(f"  {count} runs without pogc                      {t_singles:8.3f} s")
    print(f"  ratio: {t_singles / t_batch:.0f}   (largest difference {agreement:.1e} of a state's range)")
    return h, t_naive, t_singles / count


def public_api(model, h: float, t_naive: float, t_naive_short: float) -> None:
    """What a user calls, against the kept library doing the same work, and the baseline of part 4."""
    t_end, t_short, count = 0.05, 0.005, 1000
    every = int(round(t_end / h))
    library = CLibrary(model)
    pogc.simulate(model, "c", t_end, h, "rk4", every=every)  # the model's first call: finds its simulator
    t_public = best_of(5, lambda: pogc.simulate(model, "c", t_end, h, "rk4", every=every))
    t_library = best_of(5, lambda: library.run_batch(t_end, h, "rk4", [library.defaults()], every=every))

    def fresh():
        again = pogc.load(ROOT / "models" / "engine.pog", P_a=0)
        pogc.simulate(again, "c", t_end, h, "rk4", every=every)
    t_load = best_of(3, lambda: pogc.load(ROOT / "models" / "engine.pog", P_a=0))
    t_fresh = best_of(3, fresh)
    print(f"Public API, C, RK4 h = {h:g}, {t_end} s of engine time (the settings of part 4), best of 5")
    print(f"  pogc.simulate on a kept Model        {t_public:8.4f} s")
    print(f"  CLibrary.run_batch, the same run     {t_library:8.4f} s   public / library: {t_public / t_library:.2f}")
    print(f"  without pogc (part 4's RK45)         {t_naive:8.4f} s   without pogc / public: {t_naive / t_public:.1f}")
    print(f"  pogc.load + pogc.simulate, cached    {t_fresh:8.4f} s   (of which the load {t_load:.4f} s; the "
          "simulator found by the model's key, not rendered)")
    values = np.random.default_rng(1).uniform(40, 240, count)
    short_every = int(round(t_short / h))
    column = list(library.params).index("R_t")

    def with_r_t(value: float) -> np.ndarray:
        params = library.defaults()
        params[column] = value
        return params

    start = time.perf_counter()
    for value in values:
        library.run_batch(t_short, h, "rk4", [with_r_t(value)], every=short_every)
    t_library_singles = time.perf_counter() - start
    start = time.perf_counter()
    for value in values:
        pogc.simulate_batch(model, "c", t_short, h, "rk4", params=[{"R_t": float(value)}], every=short_every)
    t_public_singles = time.perf_counter() - start
    start = time.perf_counter()
    pogc.simulate_batch(model, "c", t_short, h, "rk4", params=[{"R_t": float(v)} for v in values], every=short_every)
    t_public_batch = time.perf_counter() - start
    print(f"Public API, {count} runs of {t_short} s (R_t varied), the same settings")
    print(f"  {count} pogc.simulate_batch calls of one run   {t_public_singles:8.3f} s   against {count} "
          f"CLibrary.run_batch calls: {t_public_singles / t_library_singles:.2f}")
    print(f"  one pogc.simulate_batch of {count} runs      {t_public_batch:8.3f} s   {count} single calls / batch: "
          f"{t_public_singles / t_public_batch:.1f}")
    print(f"  {count} runs without pogc (part 4)            {t_naive_short * count:8.3f} s   without pogc / "
          f"public batch: {t_naive_short * count / t_public_batch:.0f}")


def stiffish_ladder(sections: int = 20) -> str:
    """An RC ladder whose conductances span three decades: time constants from 1e-3 to 1 (stiff-ish)."""
    lines = ["model stiffish", "input V: across = 1"]
    chain = ["V ->"]
    for k in range(sections):
        lines += [f"param G_{k}: positive = {10 ** (k % 4)}", f"param C_{k}: positive = {1 + k % 5}",
                  f"block g{k}: static(G = G_{k})", f"block c{k}: dynamic(C_{k}, state = across)"]
        chain.append(f"({2 * k}) g{k} ({2 * k + 1}) c{k}")
    chain.append(f"({2 * sections}) <- 0")
    lines.append("chain { " + " ".join(chain) + " }")
    return "\n".join(lines) + "\n"


def adaptive_versus_rk45(model, label: str, t_end: float) -> None:
    """The generated C's Dormand-Prince 5(4) against solve_ivp's RK45 (the same pair) at equal tolerances."""
    library, naive, u, z0 = _sides(model)
    n_z = len(z0)
    dt = t_end / 100
    grid = np.arange(101) * dt
    exact = _converged(naive, u, z0, t_end, t_eval=grid).y.T
    moved = np.maximum(np.ptp(exact, axis=0), 1e-300)
    print(f"Adaptive, {label}: generated C (Dormand-Prince 5(4), ctypes) against solve_ivp RK45 on the lambdified "
          f"rhs, the same rtol and atol = rtol * 1e-2, output every {dt:g} s over {t_end:g} s")
    for rtol in (1e-6, 1e-9):
        atol = rtol * 1e-2
        rows = {}

        def c_run():
            rows["c"] = library.run_batch(t_end, dt, "adaptive", [library.defaults()], rtol=rtol, atol=atol,
                                          books=False)[0]

        def naive_run():
            rows["naive"] = solve_ivp(lambda t, z: naive(t, z, u), (0, t_end), z0, method="RK45", rtol=rtol,
                                      atol=atol, t_eval=grid).y.T

        t_c, t_naive = best_of(3, c_run), best_of(3, naive_run)
        e_c = float(np.max(np.abs(rows["c"][:, 1:1 + n_z] - exact) / moved))
        e_naive = float(np.max(np.abs(rows["naive"] - exact) / moved))
        print(f"  rtol {rtol:g}: C {t_c:8.4f} s (error {e_c:.1e})   RK45 {t_naive:8.4f} s (error {e_naive:.1e})"
              f"   ratio {t_naive / t_c:.1f}")


def python_single_run_versus_batch_path(model, t_end: float = 0.02, dt: float = 2e-5) -> None:
    """The generated Python's single-run RK4, in plain floats, against the same module's batch path run on a
    batch axis of one (NumPy arrays), the same steps and books, on the full engine (many branches)."""
    module = load_module(model)
    p, u = module.params(), module.inputs()
    single = module.simulate(t_end, dt, "rk4", p=p, u=u, every=50)
    batched = module.simulate(t_end, dt, "rk4", p=p[:, None], u=u[:, None], every=50)
    difference = float(np.max(np.abs(single["z"] - batched["z"][..., 0])))
    t_single = best_of(3, lambda: module.simulate(t_end, dt, "rk4", p=p, u=u, every=50))
    t_batch = best_of(1, lambda: module.simulate(t_end, dt, "rk4", p=p[:, None], u=u[:, None], every=50))
    print(f"Python RK4, one run of the full engine, {round(t_end / dt)} steps of {dt:g} s")
    print(f"  plain floats (the single-run path)   {t_single:8.3f} s")
    print(f"  NumPy arrays (a batch of one)         {t_batch:8.3f} s")
    print(f"  ratio: {t_batch / t_single:.0f}   (largest difference {difference:.1e})")


def main() -> None:
    model = pogc.load(ROOT / "models" / "engine.pog")
    module = load_module(model)
    c_versus_hand(model)
    python_versus_lambdify(model, module)
    batch_versus_single(module)
    h, t_naive, t_naive_short = c_library_versus_lambdify(pogc.load(ROOT / "models" / "engine.pog", P_a=0))
    adaptive_versus_rk45(pogc.load(ROOT / "models" / "engine.pog", P_a=0), "the engine (P_a = 0)", 0.05)
    adaptive_versus_rk45(pogc.compile_source(stiffish_ladder(), "stiffish.pog"), "a stiff-ish RC ladder", 5.0)
    python_single_run_versus_batch_path(pogc.load(ROOT / "models" / "engine_full.pog"))
    public_api(pogc.load(ROOT / "models" / "engine.pog", P_a=0), h, t_naive, t_naive_short)


if __name__ == "__main__":
    sys.exit(main())
