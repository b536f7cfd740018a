"""Symbolic derivation of the six formulations against the paper's Appendix 1."""
from __future__ import annotations

import numpy as np
import pytest

from analytic.shell_pendulum import handbook
from analytic.shell_pendulum.derivation import (compare_with_handbook, derive,
                                                energy_route_mismatch, random_states)
from analytic.shell_pendulum.formulations import FORMULATIONS

NAMES = tuple(FORMULATIONS)


@pytest.mark.parametrize("name", NAMES)
def test_every_printed_entry_matches_the_derivation(name):
    cmp = compare_with_handbook(name)
    assert len(cmp) == 18
    bad = [(c.entry, c.printed, c.derived) for c in cmp if not c.agrees]
    assert bad == []


@pytest.mark.parametrize("name", NAMES)
def test_printed_energies_equal_the_physical_energies(name):
    mism = energy_route_mismatch(name)
    assert mism["T"] < 1e-13 and mism["V"] < 1e-13


@pytest.mark.parametrize("name", NAMES)
def test_printed_and_physical_routes_give_the_same_equations(name):
    """Second route at the level of the equations: Lagrange on the printed T, V."""
    a, b = derive(name, "physical").entries(), derive(name, "printed").entries()
    import sympy as sp
    pts = random_states(10, seed=11)
    for entry in a:
        f = sp.lambdify(list(pts[0]), [a[entry], b[entry]], "math")
        for p in pts:
            x, y = f(*p.values())
            assert abs(x - y) <= 1e-12 * max(1.0, abs(x)), (entry, x, y)


def test_comparison_detects_a_wrong_entry(monkeypatch):
    """The check can fail: a sign flipped in the print is reported as a disagreement."""
    book = {k: dict(v) for k, v in handbook.HANDBOOK.items()}
    book["C"]["C11"] = "-2*M2*R*e*sin(th1 + th2)"
    monkeypatch.setattr("analytic.shell_pendulum.derivation.HANDBOOK", book)
    cmp = {c.entry: c for c in compare_with_handbook("C")}
    assert not cmp["C11"].agrees and cmp["C11"].max_rel_diff > 0.1
    assert all(c.agrees for e, c in cmp.items() if e != "C11")


@pytest.mark.parametrize("name", NAMES)
def test_mass_matrix_is_symmetric_positive_definite(name):
    d = derive(name)
    import sympy as sp
    f = sp.lambdify(list(random_states(1)[0]), d.mass_matrix, "numpy")
    for p in random_states(20, seed=7):
        A = np.array(f(*p.values()), dtype=float)
        np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-14)
        assert np.all(np.linalg.eigvalsh(A) > 0)


@pytest.mark.parametrize("name", NAMES)
def test_all_formulations_give_the_same_physical_acceleration(name):
    """Same observables in, same observable accelerations out (S maps q'' to theta'')."""
    from analytic.shell_pendulum.numeric import _acceleration_function
    from analytic.shell_pendulum.params import ShellPendulumParams
    rng = np.random.default_rng(3)
    ref, form = FORMULATIONS["C"], FORMULATIONS[name]
    for _ in range(20):
        p = ShellPendulumParams(*rng.uniform(0.05, 3.0, 9))
        theta, dtheta, tau = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2), rng.uniform(-2, 2)
        out = []
        for f in (ref, form):
            q, dq = f.coordinates(theta, dtheta)
            Q = f.motor_torque_map() * tau
            dd = _acceleration_function(f.name)(*q, *dq, *Q, *p.as_tuple())
            out.append(f.S @ np.array(dd))
        np.testing.assert_allclose(out[1], out[0], rtol=1e-11, atol=1e-11)


def test_torque_maps_match_the_print():
    printed = {"A": (-1, 0), "B": (1, 1), "C": (0, 1), "D": (0, 1), "E": (-1, 1), "F": (1, 0)}
    for name, q in printed.items():
        np.testing.assert_array_equal(FORMULATIONS[name].motor_torque_map(), q)
    # the paper's third curve: formulation C with the reaction torque in Q1 too
    np.testing.assert_array_equal(FORMULATIONS["C"].excess_torque_map(), (-1, 1))
