"""The public API (``crossval.api.ModelSystem``) as a user meets it: inputs by name, rates fed
from the law, observers that see fresh data, parameters by name, premises that say where.

Each test here would have caught a plausible mistake in the core or the API (the mutation
test of the project's history: parameters read in the map's order, actuators looked up by
position, CSV columns taken by position, a premise's "left at" note dropped).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from crossval.api import ModelSystem, Premise
from crossval.core import Tolerance, UsageError
from crossval.core.harness import run
from crossval.core.inputs import with_input
from crossval.core.signals import Ramp, SinePulse, Step, held_rates, OpenLoop
from crossval.systems import register

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cart_pole  # noqa: E402

LAW = {"F": Step(0.5), "T": SinePulse(0.05, 0.5)}


def _records(system, **kw):
    register(system)
    return {r.metric: r.value for r in run(system, jobs=1, checks=False, **kw).records}


def test_law_channels_go_by_name_not_by_position():
    """Channels listed in another order than the model's inputs give the same result, and the
    twin drives its actuators by name (a dummy actuator comes first in the file)."""
    a = _records(cart_pole.two_input_system("two_ab", LAW))
    b = _records(cart_pole.two_input_system("two_ba", dict(reversed(list(LAW.items())))))
    assert a == b
    assert a["x_max_abs"] < 1e-6 and a["theta_max_abs"] < 1e-6


def test_a_misspelt_channel_is_refused_before_any_run():
    system = register(cart_pole.two_input_system("two_typo", {"F": Step(0.5), "Tq": Step(0.1)}))
    with pytest.raises(UsageError, match=r"\['F', 'Tq'\].*\['F', 'T'\].*unknown \['Tq'\].*missing \['T'\]"):
        run(system, jobs=1, checks=False)


def test_two_channels_on_one_actuator_are_refused_at_registration():
    with pytest.raises(ValueError, match="'push' is given two channels"):
        cart_pole.two_input_system("two_twice", LAW, inputs={"F": "push", "T": "push"})
    with pytest.raises(ValueError, match="model's inputs are"):
        cart_pole.two_input_system("two_unknown", LAW, inputs={"F": "push", "Q": "twist"})


def test_parameters_are_read_by_name_whatever_the_map_order():
    reordered = dict(reversed(list(cart_pole.PARAMETERS.items())))
    a = cart_pole.two_input_system("two_p1", LAW)
    b = cart_pole.two_input_system("two_p2", LAW, parameters=reordered)
    pa, pb = a.load(a.mjcf), b.load(b.mjcf)
    assert pa == pb
    assert dict(zip(a.model.param_names, pa))["lz"] == -0.35
    assert _records(b) == _records(a)


def test_csv_columns_go_by_name_not_by_position():
    system = register(cart_pole.two_input_system("two_csv", LAW))
    sc = system.scenario_list[0]
    times = np.arange(0, sc.t_final, sc.hold_period)
    F, T = 0.5 * np.ones_like(times), 0.05 * np.sin(times)
    forward = lambda s: with_input(s, times, np.c_[F, T], ["F", "T"], system.actuator_channels)   # noqa: E731
    backward = lambda s: with_input(s, times, np.c_[T, F], ["twist", "push"], system.actuator_channels)  # noqa: E731
    a = {r.metric: r.value for r in run(system, jobs=1, checks=False, law=forward).records}
    b = {r.metric: r.value for r in run(system, jobs=1, checks=False, law=backward).records}
    assert a == b


def test_a_failed_premise_says_where_it_was_left():
    premise = Premise("x_max_m", lambda tr: float(np.max(np.abs(tr["x"]))),
                      Tolerance(1e-4, "a premise this push must leave"),
                      lambda tr: f"t = {tr.time[np.argmax(np.abs(tr['x']) > 1e-4)]:.3g} s")
    system = register(cart_pole.two_input_system("two_premise", LAW, premises=[premise]))
    rec = next(r for r in run(system, jobs=1, checks=False).records if r.premise)
    assert rec.verdict == "outside" and "left at t = " in rec.note


@pytest.mark.parametrize("limit", [1e-6, 10.0])
def test_a_tolerance_not_below_the_motion_it_bounds_cannot_pass(limit):
    """The cart moves a few cm: 1e-6 m means something, 10 m would pass a twin that stayed put,
    so that record fails and says why."""
    from dataclasses import replace
    base = cart_pole.system(f"loose_{limit:g}".replace(".", "p").replace("-", "m"),
                            cart_pole.hand())
    system = register(replace(base, tolerances={"x": Tolerance(limit, "test")}))
    rec = next(r for r in run(system, jobs=1, checks=False).records if r.metric == "x_max_abs")
    if limit < 1.0:
        assert rec.passed and "did nothing" not in rec.note
    else:
        assert not rec.passed and "a candidate that did nothing would pass" in rec.note
        assert rec.value < limit                    # the value alone would have passed


def test_a_rate_input_is_fed_from_the_law():
    """A model input dX/dt drives no actuator: it is the rate of X's signal (the Ramp's slope
    at each period's sample instant; a held file's jump spread over the period)."""
    law = OpenLoop({"Omega": Ramp(0.2, 0.0, 0.05, 1.0)}, 0.01)
    assert np.allclose(held_rates(law, 8)[:, 0], [0.2] * 5 + [0.0] * 3)
    from crossval.core.signals import Held
    held = Held(("Omega",), np.array([[1.0], [1.5], [1.5], [2.5]]), 0.5)
    assert np.allclose(held_rates(held, 4)[:, 0], [0.0, 1.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="no rate"):
        held_rates(OpenLoop({"Omega": lambda t: t}, 0.01), 3)


def test_observers_see_the_state_they_are_given():
    """The turntable's slip premise measures the contact's slip, which does not depend on the
    ball's spin about the normal (with stale data it was the spin times the step's drift)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples" / "turntable"))
    from dataclasses import replace

    import turntable_system as ts
    from crossval.api import _twin
    from crossval.core.mjcf import load_model
    p = ts.SYSTEM.load(ts.SYSTEM.mjcf)
    slips = []
    for spin in (0.0, 2.0, 6.0):
        sc = replace(ts.ORBIT, initial={**ts.ORBIT.initial, "omega_z": spin}, t_final=0.5)
        slips.append(np.nanmax(_twin(ts.SYSTEM, p, load_model(ts.SYSTEM.mjcf), ts.SYSTEM.mjcf,
                                     sc)["slip_speed"]))
    assert max(slips) - min(slips) <= 1e-3 * max(slips)
    assert 1e-6 < slips[0] < 1e-3


def test_two_systems_on_one_mechanism_tell_their_files_apart():
    """The ramped table requires a name the turntable's files lack: each file is recognised as
    its own system's (the one whose requirements include the other's wins)."""
    root = Path(__file__).resolve().parents[1] / "examples" / "turntable"
    sys.path.insert(0, str(root))
    import ramped_table_system  # noqa: F401
    import turntable_system  # noqa: F401
    from crossval.systems import recognise
    assert recognise(root / "variants" / "heavy_ball.xml") == "turntable"
    assert recognise(root / "turntable.xml") == "turntable"
    assert recognise(root / "ramped_table.xml") == "ramped_table"


def test_a_skeleton_robot_runs_untouched(tmp_path):
    """``crossval new``: the skeleton's run exits 0 and its own tests pass, untouched."""
    import subprocess
    out = subprocess.run([sys.executable, "-m", "crossval.cli", "new", "my_robot", "--out",
                          str(tmp_path / "my_robot")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "my_robot"
    run_ = subprocess.run([sys.executable, "-m", "crossval.cli", "--systems",
                           "my_robot_system.py", "run", "my_robot", "--jobs", "1"], cwd=folder,
                          capture_output=True, text=True)
    assert run_.returncode == 0, run_.stdout + run_.stderr
    test = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "."],
                          cwd=folder, capture_output=True, text=True)
    assert test.returncode == 0, test.stdout + test.stderr
    again = subprocess.run([sys.executable, "-m", "crossval.cli", "new", "my_robot", "--out",
                            str(folder)], capture_output=True, text=True)
    assert again.returncode == 2 and "not an empty folder" in again.stderr


def test_systems_that_cannot_be_told_apart_are_refused_by_recognition(tmp_path):
    """Two systems with the same required names: a file of theirs is refused, with the fix
    (required_names) named; one requiring a name more is chosen."""
    from dataclasses import replace

    from crossval.core.errors import ModelError
    from crossval.systems import recognise
    register(cart_pole.two_input_system("two_same_a", LAW))
    register(cart_pole.two_input_system("two_same_b", LAW))
    with pytest.raises(ModelError, match="matches several systems.*give one of them required_names"):
        recognise(cart_pole.MJCF_TWO)
    register(replace(cart_pole.two_input_system("two_same_c", LAW),
                     required_names={"actuator": ("push", "twist", "dummy")}))
    assert recognise(cart_pole.MJCF_TWO) == "two_same_c"


def _user_file(tmp_path, body: str) -> Path:
    f = tmp_path / "user_robot.py"
    f.write_text("import sys\nsys.path.insert(0, %r)\nimport cart_pole\nfrom dataclasses import "
                 "replace\nfrom crossval.api import Tolerance, register\n" % str(Path(__file__).parent)
                 + body)
    return f


def _cli(*args):
    import subprocess
    return subprocess.run([sys.executable, "-m", "crossval.cli", *args], capture_output=True,
                          text=True)


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_an_error_in_the_users_code_is_the_users(tmp_path, jobs):
    """A to_mujoco that raises half-way: exit 2, one line naming the user's file, line and the
    exception (any --jobs); --debug prints the traceback too."""
    f = _user_file(tmp_path, "def to_mujoco(model, data, t, x, u, p):\n"
                             "    if x[0] > 1e-4:\n        raise ZeroDivisionError('oops')\n"
                             "    cart_pole.to_mujoco(model, data, t, x, u, p)\n"
                             "SYSTEM = register(replace(cart_pole.system('user_err', cart_pole.hand()),"
                             " to_mujoco=to_mujoco))\n")
    out = _cli("--systems", str(f), "equations", "user_err", "--states", "10", "--jobs", jobs)
    assert out.returncode == 2, out.stderr
    line = out.stderr.strip().splitlines()
    assert len(line) == 1 and f"{f}, line 8, in to_mujoco: ZeroDivisionError: oops" in line[0]
    debug = _cli("--debug", "--systems", str(f), "equations", "user_err", "--states", "10",
                 "--jobs", jobs)
    assert debug.returncode == 2 and "Traceback" in debug.stderr and "raise ZeroDivisionError" in debug.stderr


def test_a_mis_wired_system_is_refused_before_any_run(tmp_path):
    f = _user_file(tmp_path, "SYSTEM = register(replace(cart_pole.system('user_tol', cart_pole.hand()),"
                             " tolerances={'y': Tolerance(1e-6, 'no such observable')}))\n")
    out = _cli("--systems", str(f), "run", "user_tol")
    assert out.returncode == 2 and "a tolerance is given for 'y', but observe_model returns ['x']" in out.stderr
    g = _user_file(tmp_path, "SYSTEM = register(replace(cart_pole.system('user_shape', cart_pole.hand()),"
                             " observe_model=lambda t, x, u, p: {'x': x[:2]}))\n")
    out = _cli("--systems", str(g), "run", "user_shape")
    assert out.returncode == 2 and "has shape (2,) from observe_model and () from observe_mujoco" in out.stderr
