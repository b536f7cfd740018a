"""Generated straight-line code run on arrays (:mod:`analytic.held.rows`): the same values as the
compiled function state by state, and a refusal where the code is not straight-line."""
from __future__ import annotations

import math
from math import sin as _sine

import numpy as np
import pytest

from analytic.held.rows import function_rows, rhs_rows
from analytic.shell_pendulum.compiled import compiled_rhs, parameter_vector
from analytic.shell_pendulum.formulations import FORMULATIONS
from analytic.shell_pendulum.inertia import mass_matrices, mass_matrix
from analytic.shell_pendulum.numeric import numeric_model


@pytest.fixture(scope="module")
def params():
    from crossval.core.harness import load
    from crossval.systems import get_system
    return load(get_system("shell_pendulum"))[1]


@pytest.mark.parametrize("name", sorted(FORMULATIONS))
def test_rhs_rows_equal_the_compiled_rhs_at_every_row(name, params):
    rhs = compiled_rhs(name)
    p = parameter_vector(numeric_model(name, params, False))
    rng = np.random.default_rng(5)
    X = rng.uniform(-10, 10, (400, 4))
    U = rng.uniform(-5, 5, (400, 1))
    T = np.zeros(400)
    rows = rhs_rows(rhs)(T, X, U, p)
    one = np.empty_like(X)
    for k in range(len(X)):
        rhs(0.0, X[k].copy(), U[k].copy(), p, one[k])
    np.testing.assert_allclose(rows, one, rtol=1e-14, atol=1e-14 * np.abs(one).max())
    M = mass_matrices(name, X[:, 0], X[:, 1], params)
    assert np.array_equal(M[7], mass_matrix(name, X[7, 0], X[7, 1], params))


def _helper(a):
    return a


def _uses_helper(a, b):
    return (_helper(a) + math.cos(b),)


def _straight(a, b):
    return (a * math.cos(b), 2.0)


def _min(a):
    return (min(a, 1.0),)


def _conditional(a):
    return (a if a > 0 else -a,)


def _nested(a):
    return (sum(x for x in (a,)),)


def _renamed(a):
    return (_sine(a),)


def test_code_that_is_not_straight_line_or_calls_a_helper_is_refused():
    for fn in (_uses_helper, _min, _conditional, _nested):
        assert function_rows(fn) is None, fn.__name__
    got = function_rows(_straight)(np.array([1.0, 2.0]), np.array([0.0, np.pi]))
    assert got.shape == (2, 2) and np.allclose(got, [[1.0, 2.0], [-2.0, 2.0]])
    got = function_rows(_renamed)(np.array([0.0, np.pi / 2]))      # math.sin under another name
    assert np.allclose(got[:, 0], [0.0, 1.0])


def test_the_python_text_of_a_compiled_rhs_is_numbas(params):
    """The equation check runs the generated text as Python (no numba): it agrees with numba's
    compilation of the same text, for the shell's six formulations and the Sphericle's models."""
    from analytic.shell_pendulum.compiled import python_rhs
    from analytic.sphericle.compiled import dynamic_rhs
    from analytic.sphericle.compiled import parameter_vector as sphericle_p
    from crossval.core.harness import load
    from crossval.systems import get_system
    rng = np.random.default_rng(9)
    cases = [(compiled_rhs(n), python_rhs(n), parameter_vector(numeric_model(n, params, False)), 4,
              1) for n in sorted(FORMULATIONS)]
    sp = sphericle_p(load(get_system("sphericle"))[1])
    cases += [(dynamic_rhs(pn), dynamic_rhs(pn, python=True), sp, 14, 2) for pn in (False, True)]
    for compiled, python, p, nx, nu in cases:
        X = rng.uniform(-3, 3, (50, nx))
        U = rng.uniform(-2, 2, (50, nu))
        rows = rhs_rows(python)(np.zeros(50), X, U, p)
        for k in range(50):
            a, b = np.empty(nx), np.empty(nx)
            compiled(0.0, X[k].copy(), U[k].copy(), p, a)
            python(0.0, X[k].copy(), U[k].copy(), p, b)
            np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-13 * np.abs(a).max())
            np.testing.assert_allclose(rows[k], a, rtol=1e-13, atol=1e-13 * np.abs(a).max())


def test_the_butterflys_right_hand_sides_as_python_and_on_arrays_are_numbas():
    """The butterfly's check runs its generated modules' text as Python and their arithmetic over
    arrays (:mod:`analytic.butterfly.rows`, model 2 through LAPACK): both agree with numba's
    compilation, models 1 (both rolling rules) and 2 (with and without Baumgarte terms), at
    states near the constraint manifold."""
    from analytic.butterfly import excess, generated, reduced, rows
    from crossval.core.harness import load
    from crossval.systems import get_system
    bp = load(get_system("butterfly"))[1]
    rng = np.random.default_rng(11)
    p1 = reduced.parameter_vector(bp)
    cases = [(g, rows.model1_rows(g.split("_")[1]), p1, 1e-15) for g in
             ("model1_centre", "model1_outline")]
    # model 2's KKT system is solved by LAPACK on arrays: its rounding differs (the Baumgarte
    # rate 200 1/s squared multiplies the rounding of the residual Phi)
    cases += [("model2", rows.model2_rows(), excess.parameter_vector(bp, a), tol)
              for a, tol in ((0.0, 1e-12), (excess.ALPHA, 1e-11))]
    for group, on_arrays, p, tol in cases:
        n_x = 10 if group == "model2" else 4
        X = rng.uniform(-3, 3, (60, 4))
        if group == "model2":
            X = np.array([excess.consistent_state(bp, *x) for x in X])
            X[:, :5] += rng.normal(0.0, 1e-6, (60, 5))          # off the manifold: Phi enters
        U = rng.uniform(-0.05, 0.05, (60, 1))
        many = on_arrays(np.zeros(60), X, U, p)
        python, compiled = generated.python_rhs(group), generated.compiled_rhs(group)
        for k in range(60):
            a, b = np.empty(n_x), np.empty(n_x)
            compiled(0.0, X[k].copy(), U[k].copy(), p, a)
            python(0.0, X[k].copy(), U[k].copy(), p, b)
            scale = np.abs(a).max()
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-14 * scale, err_msg=group)
            np.testing.assert_allclose(many[k], a, rtol=0, atol=tol * scale, err_msg=group)


def test_the_bytecode_scan_reads_what_dis_reads():
    """The straight-line test and the global names come from the raw bytecode (fast); over every
    code object of the analytic package they are what ``dis``'s instructions say."""
    import dis
    import types
    from pathlib import Path

    from analytic.held.rows import _scan

    def walk(code):
        yield code
        for c in code.co_consts:
            if isinstance(c, types.CodeType):
                yield from walk(c)
    root = Path(__file__).resolve().parents[1] / "analytic"
    seen = 0
    for path in sorted(root.rglob("*.py")):
        for code in walk(compile(path.read_text(encoding="utf-8"), str(path), "exec")):
            ins = list(dis.get_instructions(code))
            straight = not any(isinstance(c, types.CodeType) for c in code.co_consts) and not any(
                "JUMP" in i.opname or i.opname in ("FOR_ITER", "SEND") for i in ins)
            names = frozenset(i.argval for i in ins if i.opname == "LOAD_GLOBAL")
            assert _scan.__wrapped__(code) == (straight, names), (path, code.co_name)
            seen += 1
    assert seen > 500
    # extended arguments: more than 256 names (a global's index needs EXTENDED_ARG), a far jump
    many = "def f():\n    return (" + " + ".join(f"g{i}" for i in range(400)) + ")\n"
    far = "def h(a):\n    if a:\n" + "".join(f"        a = a.x{i}\n" for i in range(300)) + "    return a\n"
    for text, straight in ((many, True), (far, False)):
        code = next(c for c in compile(text, "<synthetic>", "exec").co_consts
                    if isinstance(c, types.CodeType))
        assert any(i.opname == "EXTENDED_ARG" for i in dis.get_instructions(code))
        names = frozenset(i.argval for i in dis.get_instructions(code) if i.opname == "LOAD_GLOBAL")
        assert _scan.__wrapped__(code) == (straight, names)
        assert len(names) == (400 if straight else 0)
