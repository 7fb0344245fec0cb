"""Coupling methods on the quarter car against the monolithic reference (DOP853, rtol 1e-12):
Jacobi vs Gauss-Seidel convergence tables, multirate, adaptive/ECCO variable steps, power bonds and
result writers (decimation, Parquet, bounded recorder memory)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

import cosim
from cosim.describe.scenario import load
from cosim.run.algorithms.gauss_seidel import step_order
from cosim.run.execution import Execution
from cosim.systems.quarter_car.reference import QuarterCarParams, simulate_reference

P = QuarterCarParams()


def rel_error(df: pd.DataFrame, col: str = "sprung.x") -> float:
    ref = simulate_reference(P, df.index.values)
    return float(np.max(np.abs(df[col].values - ref[col].values)) / np.max(np.abs(ref[col].values)))


def run(**kw) -> Execution:
    ex = Execution(load("quarter-car"), **kw)
    with ex:
        ex.initialize()
        ex.run()
        ex.df = ex.result()
        ex.calls = {n: u.fmi_calls["doStep"] for n, u in ex.units.items()}
    return ex


def test_error_table_jacobi_and_gauss_seidel(built_fmus):
    """1 s, H = 2, 1, 0.5 ms; both methods, rate-input extrapolation orders 0, 1, 2. Measured orders
    of convergence must be the extrapolation order + 1 (within 0.3)."""
    steps = (2e-3, 1e-3, 5e-4)
    table = {}
    for method in ("jacobi", "gauss-seidel"):
        for order in (0, 1, 2):
            table[method, order] = [rel_error(cosim.simulate("quarter-car", stop_time=1.0, step=h, method=method,
                                                             extrapolation=order, outputs=["sprung.x"],
                                                             progress=False)) for h in steps]
    print("\nmax |x_s - x_ref| / max |x_ref| over 1 s")
    print(f"{'method':>13} {'order':>5} " + " ".join(f"H={h:.0e}" for h in steps) + "   observed orders")
    for (method, order), errs in table.items():
        obs = [math.log(errs[i] / errs[i + 1]) / math.log(2) for i in range(2)]
        print(f"{method:>13} {order:>5} " + " ".join(f"{e:9.3e}" for e in errs) + "   "
              + " ".join(f"{o:.2f}" for o in obs))
        assert errs[0] > errs[1] > errs[2]
        assert abs(obs[-1] - (order + 1)) < 0.3, (method, order, obs)
    assert table["gauss-seidel", 2][-1] < 1e-5 and table["jacobi", 2][-1] < 1e-5


def test_gauss_seidel_order_starts_with_sources(built_fmus):
    ex = Execution(load("quarter-car"), stop_time=0.01, step=1e-3, method="gauss-seidel")
    with ex:
        ex.initialize()
        order = step_order(ex)
        assert order[0] == "road" and sorted(order) == sorted(ex.units)
        assert "gauss-seidel" in ex.algorithm.describe()


def test_multirate_substeps(built_fmus):
    """sprung takes 4 and unsprung 2 sub-steps per 1 ms macro step with the force polynomial evaluated
    along the step; doStep counts prove it, the error stays at the single-rate level (within 10 %)."""
    base = run(stop_time=1.0, step=1e-3, outputs=["sprung.x"])
    multi = run(stop_time=1.0, step=1e-3, outputs=["sprung.x"], substeps={"sprung": 4, "unsprung": 2})
    e0, e1 = rel_error(base.df), rel_error(multi.df)
    print(f"\nsingle-rate error {e0:.3e}, multirate error {e1:.3e}")
    assert e1 < 1.1 * e0
    assert multi.calls["sprung"] == 4 * base.calls["sprung"]
    assert multi.calls["unsprung"] == 2 * base.calls["unsprung"]
    assert multi.calls["road"] == base.calls["road"]


def test_adaptive_error_control_with_rejection(built_fmus):
    rows = []
    for rtol in (1e-3, 1e-5):
        ex = run(stop_time=1.0, step=1e-4, method="adaptive", rtol=rtol, outputs=["sprung.x"])
        a = ex.algorithm
        rows.append((rtol, rel_error(ex.df), a.accepted, a.rejected, min(a.steps), max(a.steps)))
    print("\nadaptive: rtol, error, accepted, rejected, min step, max step")
    for r in rows:
        print("  {:.0e} {:.3e} {:5d} {:5d} {:.2e} {:.2e}".format(*r))
    (_, e3, n3, rej3, *_), (_, e5, n5, rej5, *_) = rows
    assert e5 < e3 / 5 and e5 < 1e-3
    assert n5 > n3 and rej3 > 0 and rej5 > 0
    assert n5 < 1000  # far fewer steps than a fixed 1 ms grid needs for this error


def test_power_bonds_and_energy_residual(built_fmus):
    dfs = {o: cosim.simulate("quarter-car", stop_time=1.0, step=1e-3, extrapolation=o, power=True, progress=False)
           for o in (0, 2)}
    df = dfs[2]
    bond = "bond.tire.top--unsprung.bottom"
    assert df.attrs["units"][f"{bond}.power"] == "W" and df.attrs["units"][f"{bond}.residual"] == "J"
    np.testing.assert_allclose(df[f"{bond}.power"], df["tire.f_top"] * df["unsprung.v"], rtol=1e-12, atol=1e-15)
    res = {o: max(abs(d[c].iloc[-1]) for c in d.columns if c.endswith(".residual")) for o, d in dfs.items()}
    print(f"\nresidual work after 1 s: ZOH {res[0]:.3e} J, order 2 {res[2]:.3e} J")
    assert res[0] > 100 * res[2]
    assert df[f"{bond}.residual"].iloc[0] == 0.0


def test_ecco_and_energy_control(built_fmus):
    out = {}
    for rtol in (1e-3, 1e-5):
        ex = run(stop_time=1.0, step=1e-4, method="ecco", rtol=rtol, outputs=["sprung.x"])
        out[rtol] = (rel_error(ex.df), len(ex.df))
        assert any(c.endswith(".residual") for c in ex.df.columns)
    print(f"\necco: rtol 1e-3 error {out[1e-3][0]:.3e} ({out[1e-3][1]} points), "
          f"rtol 1e-5 error {out[1e-5][0]:.3e} ({out[1e-5][1]} points)")
    assert out[1e-5][0] < out[1e-3][0] / 5 and out[1e-5][1] > out[1e-3][1]
    ex = run(stop_time=1.0, step=1e-4, method="adaptive", control="energy", rtol=1e-5, outputs=["sprung.x"])
    err = rel_error(ex.df)
    print(f"adaptive control=energy rtol 1e-5: error {err:.3e}, {ex.algorithm.accepted} steps, "
          f"{ex.algorithm.rejected} rejected")
    assert err < 1e-2


def test_decimation_parquet_and_bounded_recorder(built_fmus, tmp_path):
    pq_path, csv_path = tmp_path / "r.parquet", tmp_path / "r.csv"
    df = cosim.simulate("quarter-car", stop_time=0.2, step=1e-4, every=100, out=pq_path, progress=False)
    assert len(df) == 21
    np.testing.assert_allclose(df.index.values, np.arange(21) * 0.01, atol=1e-12)
    back = pd.read_parquet(pq_path).set_index("time")
    np.testing.assert_array_equal(back.values, df.values)
    cosim.simulate("quarter-car", stop_time=0.2, step=1e-4, every=100, out=csv_path, progress=False)
    assert len(pd.read_csv(csv_path)) == 21
    ex = Execution(load("quarter-car"), stop_time=0.5, step=1e-4, every=1000)
    with ex:
        ex.initialize()
        ex.run()
        rec = ex.recorder
        held = rec._data.nbytes
        assert len(ex.result()) == 6
        # sized for the run's 6 decimated rows (reserve), not for its 5001 steps: nothing grows per step
        assert held == 6 * (len(rec.columns) + 1) * 8
