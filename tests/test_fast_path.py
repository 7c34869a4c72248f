"""The allocation-free internals of the fast path agree with the public functions."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from slungload import default_mission, fly
from slungload import geometry as g
from slungload import jets as j
from slungload import trajectories as tr
from slungload.models import layout as ly
from slungload.simulation import kernel as kn
from slungload.simulation.mission import kernel_args, pack


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_fma_rounds_once():
    rng = np.random.default_rng(1)
    for a, b, c in rng.standard_normal((200, 3)):
        assert g.fma(a, b, c) == float(Fraction(a) * Fraction(b) + Fraction(c))


def test_rotation_products_match_numpy():
    rng = np.random.default_rng(2)
    for _ in range(50):
        R = _rotation(rng)
        v = rng.standard_normal(3)
        x = np.zeros(ly.NX)
        x[ly.ROT : ly.ROT + 9] = R.ravel()
        np.testing.assert_allclose(g.rot_apply_t(x, ly.ROT, *v), R @ v, rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            g.rot_apply_transpose_t(x, ly.ROT, *v), R.T @ v, rtol=0, atol=1e-15
        )


@pytest.mark.parametrize("nd", [0, 4, 6, 13])
def test_evaluate_into_matches_polynomial_derivatives(nd):
    rng = np.random.default_rng(3)
    c = rng.standard_normal((3, 12))
    T = 7.5
    for t in (-1.0, 0.0, 2.3, 7.5, 9.0):
        out = np.full((nd + 1, 3), np.nan)
        tr.evaluate_into(c, T, t, nd, out)
        s = min(max(t / T, 0.0), 1.0)
        for k in range(nd + 1):
            want = np.zeros(3)
            if k == 0 or 0.0 <= t <= T:
                want = np.array([npoly.polyval(s, npoly.polyder(c[a], k)) for a in range(3)])
                want /= T**k
            np.testing.assert_allclose(out[k], want, rtol=1e-12, atol=1e-12)


def test_boundary_solve_matches_lapack():
    rng = np.random.default_rng(4)
    A = rng.standard_normal((6, 6))
    B = rng.standard_normal((6, 3))
    want = np.linalg.solve(A, B)
    tr._solve_in_place(A.copy(), got := B.copy())
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_column_jets_give_the_matrix_jets_results():
    rng = np.random.default_rng(5)
    b3 = rng.standard_normal((3, 3)) * 0.1
    b3[0] = [0.1, -0.2, 0.97]
    b3 = j.jet_normalize(b3)
    Rj = j.desired_rotation_jet(b3, 0.3)
    b1 = np.empty((3, 3))
    b2 = np.empty((3, 3))
    work = np.empty((9, 3))
    j.desired_rotation_jet_cols_into(b3, 0.3, b1, b2, work)
    np.testing.assert_array_equal(Rj[:, :, 0], b1)
    np.testing.assert_array_equal(Rj[:, :, 1], b2)
    Om, Omd = j.rotation_jet_omega(Rj[0], Rj[1], Rj[2])
    Om2, Omd2 = np.empty(3), np.empty(3)
    j.rotation_jet_omega_cols_into(b1, b2, b3, Om2, Omd2, work)
    np.testing.assert_array_equal(Om, Om2)
    np.testing.assert_array_equal(Omd, Omd2)


def test_geometric_guards_need_no_derivative():
    """Slack cable, load in the air: the guards come from the geometry alone."""
    m = default_mission()
    a = pack(m, "os4")
    out = kn.simulate(*kernel_args(m, a))
    ctx = (out[5], a["cpull"], float(a["Tpull"]), out[4], float(a["M"][ly.M_TTRANS]),
           a["P"], a["Pc"], a["Gn"], a["M"], a["S"], a["W"])  # fmt: skip
    x = a["x0"].copy()
    x[ly.RL + 2] += 0.3  # lift the load off the surface
    x[ly.RQ + 2] += 0.1  # and the quadrotor
    flags = np.zeros(ly.NF, dtype=np.int64)
    u = np.full(ly.NU, 200.0)
    g_ws = np.empty(kn.N_GUARDS)
    dx = np.full(x.shape[0], 7.0)
    kn.guards_ws(1.0, x, flags, u, ctx, g_ws, dx, kn.workspace())
    assert (dx == 7.0).all()  # no derivative evaluated
    np.testing.assert_array_equal(np.isnan(g_ws), [False, True, True, False, True, False])
    d = np.linalg.norm(x[ly.RQ : ly.RQ + 3] - x[ly.RL : ly.RL + 3])
    assert g_ws[0] == pytest.approx(a["P"][ly.P_LEN] - d, abs=1e-15)
    assert g_ws[3] == pytest.approx(x[ly.RL + 2] - a["P"][ly.P_ZSURF], abs=1e-15)
    assert g_ws[5] == pytest.approx(x[ly.RQ + 2] - a["P"][ly.P_ZSURF], abs=1e-15)


def test_runs_repeat_bit_for_bit():
    m = default_mission()
    r1 = fly(m, model="os4")
    r2 = fly(m, model="os4")
    np.testing.assert_array_equal(r1.log, r2.log)


def test_allocation_free_functions_refuse_to_allocate():
    # njit_noalloc compiles without reference counting, which is only safe for code
    # that allocates nothing: numba must refuse an allocation at compile time.
    from numba.core.errors import NumbaError

    from slungload._jit import njit_noalloc

    @njit_noalloc(cache=False, python=True)
    def allocates(n):
        return np.empty(n)[0]

    with pytest.raises(NumbaError):
        allocates(3)


def test_inlining_is_not_inherited_by_callees():
    # numba lets a function compiled from inside a forceinline function inherit the
    # flag; njit_noalloc's explicit default keeps a callee's inlining its own, not a
    # matter of which caller compiled it first (slungload._jit)
    import numba

    from slungload._jit import njit_noalloc

    @njit_noalloc(cache=False)
    def callee(a):
        return a + 1.0

    @numba.njit(cache=False)
    def plain_callee(a):
        return a + 2.0

    @njit_noalloc(cache=False, forceinline=True, python=True)
    def hot(a):
        return callee(a) + plain_callee(a)

    def always_inline(d):
        import llvmlite.binding as llvm

        sig = d.signatures[0]
        name = d.overloads[sig].fndesc.llvm_func_name
        fn = llvm.parse_assembly(d.inspect_llvm(sig)).get_function(name)
        return b"alwaysinline" in b" ".join(fn.attributes)

    assert hot(1.0) == 5.0
    assert always_inline(hot)
    assert not always_inline(callee)
    # what the explicit default prevents: a plain njit callee inherits the flag
    assert always_inline(plain_callee)


def test_error_model_is_not_inherited_by_callees():
    # numba lets a callee compiled first from a plain njit caller take its error model
    # (Python's: a division by zero raises); njit_noalloc's explicit "numpy" keeps a
    # function's semantics and code its own whichever caller compiles it first
    import numba

    from slungload._jit import njit_noalloc

    @njit_noalloc(cache=False)
    def ratio(a, b):
        return a / b

    @numba.njit(cache=False)
    def plain_caller(a, b):
        return ratio(a, b)

    @numba.njit(cache=False)
    def plain_ratio(a, b):
        return a / b

    @numba.njit(cache=False, error_model="numpy")
    def numpy_caller(a, b):
        return plain_ratio(a, b)

    @numba.njit(cache=False)
    def alone(a, b):
        return a / b

    assert plain_caller(1.0, 0.0) == np.inf
    # what the explicit default prevents: a plain callee takes its first caller's model,
    # though on its own a plain njit function raises
    assert numpy_caller(1.0, 0.0) == np.inf
    with pytest.raises(ZeroDivisionError):
        alone(1.0, 0.0)


def test_functions_for_the_compiled_core_only_refuse_a_python_call():
    # compiled without a Python entry point (slungload._jit): compiled callers use them,
    # a call from Python raises a clear error (numba itself would jump to a null entry
    # point and crash the interpreter), and python=True keeps the entry point
    from slungload._jit import CoreDispatcher, njit_noalloc

    @njit_noalloc(cache=False)
    def core_only(a):
        return 2.0 * a

    @njit_noalloc(cache=False, python=True)
    def entry(a):
        return core_only(a) + 1.0

    assert entry(1.5) == 4.0
    with pytest.raises(TypeError, match=r"core_only is compiled for the compiled core only"):
        core_only(1.5)
    assert core_only.py_func(1.5) == 3.0
    assert isinstance(core_only, CoreDispatcher) and not isinstance(entry, CoreDispatcher)
    assert core_only.signatures  # compiled, for its compiled caller


def test_python_calls_only_functions_with_a_python_entry_point():
    # the package's plain Python functions (and the benchmarks', examples' and studies')
    # call njit_noalloc functions only if these keep their entry point (python=True):
    # the others raise when called from Python (test above), on paths the tests may not
    # reach (a test's own calls are run)
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    dirs = ("src", "benchmarks", "examples", "studies")
    trees = {p: ast.parse(p.read_text()) for d in dirs for p in sorted((root / d).rglob("*.py"))}
    core_only, jitted = set(), set()
    for tree in trees.values():
        for fn in ast.walk(tree):
            if isinstance(fn, ast.FunctionDef):
                decs = [ast.unparse(d) for d in fn.decorator_list]
                if any("njit" in d or "overload" in d or "intrinsic" in d for d in decs):
                    jitted.add(fn)
                if any("njit_noalloc" in d and "python=True" not in d for d in decs):
                    core_only.add(fn.name)
    assert len(core_only) > 40  # the scan sees the package
    bad = []
    for path, tree in trees.items():
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef) or fn in jitted:
                continue
            inner = {n for f in ast.walk(fn) if f is not fn and isinstance(f, ast.FunctionDef)
                     for n in ast.walk(f)}  # fmt: skip
            for call in ast.walk(fn):
                if isinstance(call, ast.Call) and call not in inner:
                    f = call.func
                    name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
                    if name in core_only:
                        bad.append(f"{path.name}:{call.lineno} {fn.name} calls {name}")
    assert not bad, bad


def test_flight_periods_and_the_kernel_share_the_run_state():
    # the kernel's loop and a Flight advanced period by period fly the same periods:
    # after a transport start (phase 1 from t = 0) both end at the same time with the
    # same transport path and the same state
    from slungload.simulation.stepper import Flight

    m = default_mission()
    m = m.model_copy(update={"integration": m.integration.model_copy(update={"stop_time": 0.5})})
    a = pack(m, "os4")
    flags = a["flags0"].copy()
    flags[ly.F_PHASE] = 1
    flags[ly.F_TAUT] = 1
    flags[ly.F_GROUND] = 0
    flags[ly.F_QGROUND] = 0
    x = a["x0"].copy()
    x[ly.RQ : ly.RQ + 3] = x[ly.RL : ly.RL + 3] + [0.0, 0.0, m.cable.length]
    x[ly.RL + 2] += 0.2
    x[ly.RQ + 2] += 0.2
    r = fly(m, model="os4", initial_state=(x, flags))
    f = Flight(m, "os4", initial_state=(x, flags))
    assert np.isfinite(f.t_end) and f.t_switch == 0.0
    u = np.zeros(ly.NU)
    diag = np.empty(ly.ND)
    while not f.done:
        kn.controller(f.t, f.measured(), f.flags, f.ctx(), u, diag)
        f.step(u.copy())
    assert f.t == r.t_final == pytest.approx(0.5)
    np.testing.assert_array_equal(f.ctrans, r.transport_path.coefficients)
    np.testing.assert_array_equal(f.x[: ly.NX], r.log[-1, kn.L_X : kn.L_X + ly.NX])


def test_log_capacity_follows_the_stop_time():
    from slungload.simulation.mission import log_capacity

    m = default_mission()
    short = m.model_copy(
        update={"integration": m.integration.model_copy(update={"stop_time": 1.0})}
    )
    assert log_capacity(short) < log_capacity(m) - 20000
    r = fly(short, model="design")
    assert r.ok and r.t_final == pytest.approx(1.0) and len(r.log) >= 1000


def test_functions_inlined_call_only_functions_that_set_their_own_inlining():
    # a plain @njit callee of a forceinline function would inherit the flag (above):
    # every package function called from one must be an njit_noalloc function
    import ast
    from pathlib import Path

    import slungload

    defs: dict[str, list[list[str]]] = {}
    trees = []
    for p in Path(slungload.__file__).parent.rglob("*.py"):
        tree = ast.parse(p.read_text())
        trees.append(tree)
        for n in tree.body:
            if isinstance(n, ast.FunctionDef):
                defs.setdefault(n.name, []).append([ast.unparse(d) for d in n.decorator_list])
    inlined, offenders = 0, []
    for tree in trees:
        for n in tree.body:
            if not isinstance(n, ast.FunctionDef):
                continue
            if not any("forceinline=True" in ast.unparse(d) for d in n.decorator_list):
                continue
            inlined += 1
            for c in ast.walk(n):
                name = getattr(c.func, "id", None) if isinstance(c, ast.Call) else None
                decorated = defs.get(name, [])
                if decorated and not any("njit_noalloc" in d for ds in decorated for d in ds):
                    if any("njit" in d for ds in decorated for d in ds):
                        offenders.append(f"{n.name} -> {name}")
    assert inlined >= 10  # the kernel's, the model's and the controller's hot functions
    assert offenders == []


@pytest.mark.parametrize("model", ["design", "os4"])
def test_every_logged_row_is_written_whole(model):
    # the log is not filled before a flight (mission.new_log): every row the kernel
    # reports written must have every column written, period rows and the rows around
    # events alike; the published gains crash on OS4 (jerk, lift-off, crash rows)
    from slungload.simulation.stepper import Flight

    m = default_mission()
    sentinel = 1.2345e300
    args = kernel_args(m, pack(m, model))
    log = args[-3]
    log[:] = sentinel
    status, nrow, nev, *_ = kn.simulate(*args)
    assert nrow > 5000 and nev >= 2
    assert not np.any(log[:nrow] == sentinel)
    assert np.all(log[nrow:] == sentinel)  # and nothing beyond
    # the stepper's rows (Flight.log_row between periods, the rows fly_period writes
    # itself and the closing row), rotors at rest from 0.7 m up: the quadrotor falls and
    # crashes into the surface
    from slungload.simulation.packing import initial_state

    x0, f0 = initial_state(m, model)
    x0[ly.RQ + 2] += 0.7
    f0[ly.F_QGROUND] = 0
    f = Flight(m, model, initial_state=(x0, f0))
    f.log[:] = sentinel
    rest = np.zeros(ly.NU)
    for _ in range(2000):
        f.log_row()
        if f.fly(rest, 1) == 0:
            break
    r = f.result()
    assert r.status == "crashed" and len(r.log) > 100
    assert not np.any(r.log == sentinel)


def test_flight_fly_checks_its_input_and_stops_at_the_end():
    from slungload.simulation.stepper import Flight

    m = default_mission()
    m = m.model_copy(update={"integration": m.integration.model_copy(update={"stop_time": 0.05})})
    f = Flight(m, "design")
    u = np.zeros(ly.NU)
    with pytest.raises(ValueError, match="periods"):
        f.fly(u, -1)
    with pytest.raises(ValueError, match=r"u: must have shape"):
        f.fly(np.zeros(4), 3)
    assert f.tick == 0 and f.t == 0.0  # nothing flown
    assert f.fly(u, 10) == 10 and f.tick == 10
    # the stop time (50 periods) ends it: the rest are not flown, and then none
    assert f.fly(u, 100) == 40 and f.done
    assert f.fly(u, 5) == 0
    with pytest.raises(RuntimeError, match="over"):
        f.step(u)


def test_the_reference_integrator_checks_its_tolerances_and_its_solver(monkeypatch):
    from slungload import default_mission
    from slungload.simulation import reference
    from slungload.simulation.reference import ReferenceSolverError, fly_reference

    m = default_mission().with_updates({"integration.stop_time": 0.02})
    for kw, msg in (
        ({"rtol": float("nan")}, r"rtol: must be \(0, 1\)"),
        ({"rtol": -1.0}, r"rtol: must be \(0, 1\)"),
        ({"atol": 0.0}, "atol: must be > 0"),
        ({"atol": float("inf")}, "atol: must be > 0"),
    ):
        with pytest.raises(ValueError, match=msg):
            fly_reference(m, **kw)
    with pytest.raises(TypeError, match="rtol: must be a number"):
        fly_reference(m, rtol="a")

    class Failed:  # what solve_ivp returns when it gives up
        status, message = -1, "Required step size is less than spacing between numbers."
        t = np.array([0.0, 1e-4])

    def failing(*args, **kwargs):
        return Failed()

    monkeypatch.setattr(reference, "solve_ivp", failing)
    with pytest.raises(ReferenceSolverError, match=r"DOP853 failed at t = 0\.000100 s"):
        fly_reference(m)
