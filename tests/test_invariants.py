"""Plausibility checks that run with every result (issue 18, section 4): ``df.attrs["checks"]`` and
``df.attrs["warnings"]`` (:mod:`cosim.run.invariants`). Each check is run at the scenario's defaults (passes) and
beside them (a step or an amplitude at which the check must fire), against values computed independently from
the result columns."""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim.cli import main


def _checks(df, name: str) -> dict[str, dict]:
    return {c["subject"]: c for c in df.attrs["checks"] if c["name"] == name}


def test_power_bond_check_matches_the_bond_columns_and_hides_them_unless_asked(native_fmus):
    """Quarter car (3 port connections): the check is the bond's final residual work over integral |P| dt
    (trapezoidal), computed here from the power=True columns: the monitor's sum in time order bit for bit (np.cumsum's
    last value), numpy's pairwise sum to 1e-12; without power=True the same checks, no columns."""
    kw = dict(stop_time=1.0, progress=False, runtime="native")
    plain, shown = cosim.simulate("quarter-car", **kw), cosim.simulate("quarter-car", power=True, **kw)
    assert not any(c.startswith("bond.") for c in plain.columns)
    bonds = _checks(shown, "power_bond")
    assert len(bonds) == 3 and bonds == _checks(plain, "power_bond")
    t = shown.index.to_numpy()
    for subject, check in bonds.items():
        p = np.abs(shown[f"bond.{subject}.power"].to_numpy())
        steps = 0.5 * np.diff(t) * (p[1:] + p[:-1])
        residual = abs(shown[f"bond.{subject}.residual"].iloc[-1])
        assert check["value"] == residual / float(np.cumsum(steps)[-1])
        assert check["value"] == pytest.approx(residual / float(np.sum(steps)), rel=1e-12)
        assert check["ok"] and check["value"] < 1e-6 and check["threshold"] == 1e-3  # measured 1e-9 .. 6e-9
    assert [w for w in plain.attrs["warnings"] if "power_bond" in w] == []
    # beside: every 10th row kept, the checks still see every communication point
    assert _checks(cosim.simulate("quarter-car", every=10, **kw), "power_bond") == bonds


@pytest.mark.parametrize("power", [False, True])
def test_bond_columns_not_shown_are_not_stored(native_fmus, power):
    """The tractor's 9 bonds: without power=True their 18 values of each step's row all go to one sink row after the
    others (the check takes the monitor's sums), with it to 18 rows of their own; the shown columns, the
    checks and their values are the same either way."""
    from cosim.describe.scenario import load
    from cosim.run.execution import Execution

    with Execution(load("tractor-semitrailer"), stop_time=0.05, progress=False, runtime="native", power=power) as ex:
        ex.initialize()
        ex.run()
        df = ex.result()
        dest = ex.row_columns.tolist()
        first = 1 + len(ex.record_slots)  # the row: [t, recorded, the bonds' power and residual, hinge]
        bonds = list(range(first, first + len(ex.monitor.columns)))
        stored = ex.recorder.room(0).shape[0]
    assert len(bonds) == 18
    if power:
        assert len({dest[i] for i in bonds}) == 18 and stored == len(dest)
    else:
        assert {dest[i] for i in bonds} == {stored - 1} and stored == len(dest) - 18 + 1
        assert max(d for i, d in enumerate(dest) if i not in bonds) == stored - 2
    other = cosim.simulate("tractor-semitrailer", stop_time=0.05, progress=False, runtime="native", power=not power)
    shown = [c for c in df.columns if not c.startswith("bond.")]
    assert df[shown].equals(other[shown])
    assert df.attrs["checks"] == other.attrs["checks"]


def test_bond_checks_of_a_decimated_run_that_no_other_check_reads(native_fmus):
    """A quarter car under another name (no registered limit, so no check reads any column) with every=10: the
    same three bond checks as every=1 (they come from the power monitor, not from kept rows); beside, a run of one
    step (two points) has them too."""
    from cosim.describe.scenario import load

    system = load("quarter-car")
    system.name = "quarter-car-unregistered"
    kw = dict(stop_time=0.5, progress=False, runtime="native")
    full, decimated = (cosim.simulate(system, every=e, **kw) for e in (1, 10))
    assert len(_checks(full, "power_bond")) == 3 and _checks(decimated, "power_bond") == _checks(full, "power_bond")
    assert [c for c in decimated.attrs["checks"] if c["name"] != "power_bond"] == []
    one = cosim.simulate(system, stop_time=1e-4, every=10, progress=False, runtime="native")
    assert len(one) == 1 and len(_checks(one, "power_bond")) == 3


def test_hinge_gap_and_energy_drift_of_the_triple_pendulum(native_fmus):
    """Defaults (5 ms, theta1 = 0.01 rad): every gap far below 1e-9 m, energy drift below 1e-3 of the energy
    exchanged (measured 4e-15 m and 9e-10). Beside: 0.1 s steps from 1 rad, unconverged steps kept: both fire,
    one line each."""
    df = cosim.simulate("triple-pendulum", stop_time=2.0, progress=False, runtime="native")
    gaps = _checks(df, "hinge_gap")
    assert set(gaps) == {"hinge pivot", "hinge joint1", "hinge joint2"}
    for name, check in gaps.items():
        column = df[f"hinge.{name.split()[1]}.gap"].to_numpy()
        assert check["value"] == pytest.approx(np.max(np.abs(column)), rel=1e-12) and check["ok"]
    energy = _checks(df, "energy_drift")["total energy"]
    e = df[["link1.energy", "link2.energy", "link3.energy"]].sum(axis=1).to_numpy()
    exchanged = sum(np.ptp(df[c].to_numpy()) for c in ("link1.energy", "link2.energy", "link3.energy"))
    assert energy["value"] == pytest.approx(np.max(np.abs(e - e[0])) / exchanged, rel=1e-9)
    assert energy["ok"] and df.attrs["warnings"] == []
    # on_residual="warn" keeps the corrector's unconverged steps (the default "refine" retakes them in
    # sub-steps, and then every gap meets 1e-9 m: 9 refined steps, gaps 1.8e-13 m)
    coarse = cosim.simulate("triple-pendulum", stop_time=2.0, step=0.1, parameters={"pendulum.theta1": 1.0},
                            progress=False, runtime="native", on_residual="warn")
    failed = [c for c in coarse.attrs["checks"] if not c["ok"]]
    assert {c["name"] for c in failed} >= {"hinge_gap"}
    assert len(coarse.attrs["warnings"]) == len(failed)
    assert all(w.startswith("check ") and "exceeds" in w and "\n" not in w for w in coarse.attrs["warnings"])


def test_energy_outputs_not_recorded_are_read_hidden(native_fmus):
    """The energy check reads link energies the run does not record; they stay out of the result."""
    df = cosim.simulate("triple-pendulum", stop_time=0.5, outputs=["link1.theta"], progress=False, runtime="native")
    assert "link1.energy" not in df.columns and "energy_drift" in {c["name"] for c in df.attrs["checks"]}


def test_tyre_in_tension_is_a_check_of_every_quarter_car_run(native_fmus, capsys):
    """Defaults (2 Hz, 1 cm): the tyre never pulls. Ten times the amplitude: it does, and the run says so in
    one line (CLI stderr) and in attrs["warnings"], the fraction counted independently from tire.force."""
    df = cosim.simulate("quarter-car", stop_time=3.0, progress=False, runtime="native")
    assert _checks(df, "tire_tension")["tire"]["value"] == 0.0 and df.attrs["warnings"] == []
    big = cosim.simulate("quarter-car", stop_time=3.0, parameters={"road.amplitude": 0.1}, progress=False,
                         runtime="native")
    check = _checks(big, "tire_tension")["tire"]
    assert check["value"] == pytest.approx(float(np.mean(big["tire.force"].to_numpy() > 0.0)), abs=0)
    assert 0.05 < check["value"] < 0.5 and not check["ok"]  # measured 0.219
    assert [w for w in big.attrs["warnings"] if w.startswith("check tire_tension tire: ")]
    assert main(["run", "quarter-car", "--stop-time", "1", "--set", "road.amplitude=0.1"]) == 0
    lines = [x for x in capsys.readouterr().err.splitlines() if "tire_tension" in x]
    assert len(lines) == 1 and lines[0].startswith("cosim: warning: check tire_tension tire: ")


def test_passive_hinge_chain_may_lose_energy_but_not_gain_it(native_fmus):
    """hinge-chain (dampers, gravity, no forcing): registered passive; its total energy only decreases."""
    df = cosim.simulate("hinge-chain", stop_time=1.0, progress=False, runtime="native")
    energy = _checks(df, "energy_drift")["total energy"]
    e = df[["top.energy", "mid.energy", "end.energy"]].sum(axis=1).to_numpy()
    assert e[-1] < e[0] and energy["ok"] and energy["value"] == pytest.approx(
        max(0.0, np.max(e - e[0])) / sum(np.ptp(df[c].to_numpy()) for c in ("top.energy", "mid.energy", "end.energy")),
        abs=1e-15)
