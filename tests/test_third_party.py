"""Third-party (hand-written C) FMUs through the real master, checked against analytic results.

Scenarios are TOML files in tmp_path; FMUs are compiled from tests/c_fmus at test time. The C units hold
their inputs constant over a step (no rate inputs), so the coupled results are known in closed form:

* integrator -> gain -> integrator: u2(t_k) = 3 t_k held, so x2(t_n) = sum 3 t_k H = 1.5 (t^2 - t H) for
  Jacobi (inputs from t_k) and 1.5 (t^2 + t H) for Gauss-Seidel (inputs from t_k+1, the new outputs).
* coscillator with a constant force: the damped oscillator's closed-form solution (its RK4 with 1 ms
  sub-steps is accurate to ~1e-13 here).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.build.cfmu import build_all_c_fmus


@pytest.fixture(scope="module")
def cf(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_all_c_fmus(tmp_path_factory.mktemp("c_fmus"))


def write(path: Path, components: dict[str, tuple[Path, dict]], connections=(), stop=1.0, step=0.1,
          method="jacobi", extra: str = "") -> Path:
    lines = ['name = "third-party"', "[experiment]", f"stop_time = {stop}", f"step = {step}",
             f'method = "{method}"']
    for name, (fmu, params) in components.items():
        lines += [f"[components.{name}]", f'fmu = "{fmu}"']
        if params:
            lines.append("parameters = { " + ", ".join(f'"{k}" = {v!r}' for k, v in params.items()) + " }")
    for src, dst, gain in connections:
        lines += ["[[connections]]", f'from = "{src}"', f'to = "{dst}"', f"gain = {gain}"]
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def oscillator(t: np.ndarray, m: float, k: float, c: float, x0: float, force: float) -> np.ndarray:
    """x(t) of m x'' + c x' + k x = F, x(0) = x0, v(0) = 0 (underdamped)."""
    w0 = math.sqrt(k / m)
    zeta = c / (2.0 * math.sqrt(k * m))
    wd = w0 * math.sqrt(1.0 - zeta * zeta)
    xp = force / k
    a = x0 - xp
    b = zeta * w0 * a / wd
    return xp + np.exp(-zeta * w0 * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))


@pytest.mark.parametrize("method, sign", [("jacobi", -1.0), ("gauss-seidel", 1.0)])
def test_integrator_gain_integrator_exact(cf, tmp_path, method, sign):
    s = write(tmp_path / "chain.toml",
              {"i1": (cf["cintegrator"], {"u": 1.0}), "g": (cf["cgain"], {"k": 2.0}),
               "i2": (cf["cintegrator"], {"x0": 0.25})},
              [("i1.x", "g.u", 0.5), ("g.y", "i2.u", 3.0)], stop=1.0, step=0.05, method=method)
    df = cosim.simulate(str(s), progress=False)
    t = df.index.values
    np.testing.assert_allclose(df["i1.x"], t, atol=1e-12)
    np.testing.assert_allclose(df["g.y"], t, atol=1e-12)
    np.testing.assert_allclose(df["i2.x"], 0.25 + 1.5 * (t * t + sign * t * 0.05), atol=1e-12)


def test_oscillator_with_constant_force_matches_closed_form(cf, tmp_path):
    m, k, c, x0 = 2.0, 8.0, 0.4, 0.1
    s = write(tmp_path / "osc.toml",
              {"g": (cf["cgain"], {"u": 1.5, "k": 2.0}),
               "osc": (cf["coscillator"], {"m": m, "k": k, "c": c, "x0": x0})},
              [("g.y", "osc.F", 1.0 + 1e-15)], stop=5.0, step=0.01)  # gain != 1 converts V -> N
    df = cosim.simulate(str(s), progress=False)
    ref = oscillator(df.index.values, m, k, c, x0, 3.0 * (1.0 + 1e-15))
    err = np.max(np.abs(df["osc.x"].values - ref))
    print(f"\ncoscillator vs closed form: max |x - x_ref| = {err:.2e} m")
    assert err < 1e-10


def test_minimal_fmu_without_optional_functions_runs(cf, tmp_path):
    """cminimal exports only the 19 mandatory FMI functions (fmpy cannot load it); the lazy lookup
    of the master runs it: no state, no status functions, no rollback corrector."""
    s = write(tmp_path / "min.toml", {"i": (cf["cintegrator"], {"u": 1.0}), "mn": (cf["cminimal"], {"k": 2.0})},
              [("i.x", "mn.u", 2.0)], stop=1.0, step=0.1)
    for method in ("jacobi", "gauss-seidel"):
        df = cosim.simulate(str(s), progress=False, method=method)
        np.testing.assert_allclose(df["mn.y"], 4.0 * df.index.values, atol=1e-12)


def test_discard_retry_with_exact_substep_result(cf, tmp_path):
    """cdiscard (max_step 0.01 s) fed u = 2 t by an integrator: every 0.05 s macro step is retried as
    eight 6.25 ms sub-steps (each with an exchange), so x = sum 2 t_j d = t^2 - t d, d = 6.25 ms."""
    s = write(tmp_path / "disc.toml", {"i": (cf["cintegrator"], {"u": 1.0}),
                                       "d": (cf["cdiscard"], {"max_step": 0.01})},
              [("i.x", "d.u", 2.0)], stop=0.5, step=0.05)
    df = cosim.simulate(str(s), progress=False)
    t = df.index.values
    np.testing.assert_allclose(t, np.arange(11) * 0.05, atol=1e-12)
    np.testing.assert_allclose(df["d.x"], t * t - t * 0.00625, atol=1e-12)


def test_terminate_with_oscillator_rolled_back_to_stop_time(cf, tmp_path):
    m, k, c, x0 = 1.0, 4.0, 0.2, 1.0
    s = write(tmp_path / "term.toml", {"osc": (cf["coscillator"], {"m": m, "k": k, "c": c, "x0": x0}),
                                       "t": (cf["cterminate"], {"u": 1.0, "stop_at": 0.437})},
              stop=2.0, step=0.05)
    df = cosim.simulate(str(s), progress=False)
    assert df.index[-1] == pytest.approx(0.437, abs=1e-12)
    assert df.attrs["terminated"]["unit"] == "t"
    assert df["t.x"].iloc[-1] == pytest.approx(0.437, abs=1e-12)
    assert df["osc.x"].iloc[-1] == pytest.approx(oscillator(np.array([0.437]), m, k, c, x0, 0.0)[0], abs=1e-10)


def test_multirate_substeps_of_a_c_fmu(cf, tmp_path):
    """``substeps`` in the scenario: the integrator takes 4 sub-steps per macro step (same exact result
    for a held input), the oscillator's result is unchanged to rounding."""
    s = write(tmp_path / "mr.toml", {"i": (cf["cintegrator"], {"u": 1.0}),
                                     "osc": (cf["coscillator"], {"m": 1.0, "k": 4.0, "c": 0.2, "x0": 1.0})},
              stop=1.0, step=0.1)
    text = s.read_text().replace('[components.i]\n', '[components.i]\nsubsteps = 4\n')
    s.write_text(text)
    df = cosim.simulate(str(s), progress=False, substeps={"osc": 2})
    np.testing.assert_allclose(df["i.x"], df.index.values, atol=1e-12)
    ref = oscillator(df.index.values, 1.0, 4.0, 0.2, 1.0, 0.0)
    assert np.max(np.abs(df["osc.x"].values - ref)) < 1e-10
