"""The constraint hinge corrector converges or says it did not (issue 18, section 1): re-probe when it stops
contracting, ``on_residual`` = refine / warn / fail, ``df.attrs["hinge"]``, compiled = Python loop."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.describe.scenario import builtin_path, load
from cosim.errors import SimulationError, UserError
from cosim.run import fastloop
from cosim.run.algorithms.constraint import HingeCoupling, HingeResidualError
from cosim.run.execution import Execution
from cosim.systems.balloon import chain_start

SWING = {**chain_start(pitch=(0.05, -0.05, 0.05)), "aero.reactions": 0.0}  # issue 18: blew up at 0.6 s / 0.3 s
#: issue 18's light bodies: the package and gondola carry their bobs alone (no sharing at the hinges) with
#: cosim's estimated tilt inertias (40, 1300 kg m2), so they turn fast about their mass centres. The default
#: model (issue 19: the report's I_i1 = 0 with each bob shared at its hinge) has no such fast local modes and
#: needs no refinement at 10 ms; this case keeps the refinement path exercised.
LIGHT = {**SWING, "package.I1": 40.0, "gondola.I1": 1300.0, "load_bar.lower_share": 1.0, "package.lower_share": 1.0}
POINT_HINGES = ("upper", "middle", "lower")


def gaps(df) -> float:
    return float(df[[c for c in df.columns if c.endswith(".gap")]].to_numpy().max())


def run(fast: bool, monkeypatch, method=None, **kw):
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Execution(load("balloon"), runtime="native", method=method, **kw) as ex:
            ex.initialize()
            assert (fastloop.why_not(ex) is None) == fast
            ex.run()
            df = ex.result()
            return df, dict(ex.algorithm.cost), {n: u.time for n, u in ex.units.items()}


def test_swing_at_10ms_refines_and_meets_tol_bit_identical(monkeypatch):
    """The issue's 0.05 rad swing (aero off) of the light bodies (LIGHT) at 10 ms with one correction per
    attempt: steps are re-probed and refined; every committed step meets 1e-12 m; the compiled loop (which
    hands those steps to Python) gives the same bytes, attrs, corrector cost and unit times as the Python
    loop. Beside it: the default iterations (no refinement needed there over 0.3 s)."""
    kw = dict(step=0.01, stop_time=0.3, parameters=LIGHT)
    fast = run(True, monkeypatch, method=HingeCoupling(iterations=1), **kw)
    slow = run(False, monkeypatch, method=HingeCoupling(iterations=1), **kw)
    assert fast[0].values.tobytes() == slow[0].values.tobytes()
    assert fast[0].attrs == slow[0].attrs and fast[1] == slow[1] and fast[2] == slow[2]
    rec = fast[0].attrs["hinge"]
    assert sum(r["refined_steps"] for r in rec.values()) >= 1, rec
    assert all(r["steps_above_tol"] == 0 and r["max_residual"] <= 1e-12 for r in rec.values()), rec
    assert gaps(fast[0]) <= 1e-11  # positions meet tol; the gap column also carries 1e-12 of velocity rows
    default = run(True, monkeypatch, **kw)
    assert fast[1]["reprobes"] >= 1 and default[1].get("refined_steps", 0) == 0
    # the sub-stepped steps differ from the plain ones by the coupling error of a 10 ms step (1.3e-8 rad)
    assert np.abs(default[0]["gondola.pitch"].to_numpy() - fast[0]["gondola.pitch"].to_numpy()).max() < 1e-7


def test_policies_warn_and_fail_name_hinge_time_and_residual(monkeypatch):
    """tol 1e-18 m cannot be met: 'fail' stops with one line naming hinge, time and residual; 'warn' keeps the
    steps, counts them and warns; 'refine' fails after refine_depth sub-step levels with the same line."""
    kw = dict(runtime="native", step=0.01, stop_time=0.05, parameters=SWING, progress=False)
    with pytest.raises(SimulationError, match=r"hinge \w+: residual [0-9.e+-]+ m above tol 1e-18 m at t=0 s"):
        cosim.simulate("balloon", method=HingeCoupling(tol=1e-18, on_residual="fail"), **kw)
    with pytest.raises(SimulationError, match=r"still above it in 4 sub-steps .*refine_depth=2"):
        cosim.simulate("balloon", method=HingeCoupling(tol=1e-18, refine_depth=2), **kw)
    with pytest.warns(UserWarning, match=r"above tol 1e-18 m .*on_residual='warn'"):
        df = cosim.simulate("balloon", method=HingeCoupling(tol=1e-18, on_residual="warn"), **kw)
    rec = df.attrs["hinge"]
    assert set(rec) == {*POINT_HINGES, "spin_upper", "spin_lower"}  # the spin locks (issue 19) are hinges too
    assert max(r["steps_above_tol"] for r in rec.values()) == 5  # every step of 0.05 s
    assert all(0 < rec[h]["max_residual"] < 1e-9 for h in POINT_HINGES)
    with pytest.raises(UserError, match="on_residual must be one of"):
        HingeCoupling(on_residual="ignore")


def test_on_residual_from_toml_api_and_cli(tmp_path):
    """The option reaches the method from [experiment] on_residual, simulate(on_residual=) and
    cosim run --on-residual; the CLI prints one corrector line when a step was kept above tol."""
    text = builtin_path("hinge-two-mass").read_text()
    path = tmp_path / "two.toml"
    path.write_text(text.replace("[experiment]", '[experiment]\non_residual = "fail"', 1))
    with Execution(load(path)) as ex:
        assert ex.algorithm.on_residual == "fail"
    with Execution(load(path), on_residual="warn") as ex:
        assert ex.algorithm.on_residual == "warn"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[experiment]", '[experiment]\non_residual = "never"', 1))
    with pytest.raises(UserError, match=r"bad.toml: experiment.on_residual: expected"):
        load(bad)
    with pytest.raises(UserError, match="on_residual applies to the hinge methods"):
        Execution(load("quarter-car"), on_residual="warn")
    cmd = [sys.executable, "-m", "cosim.cli", "run", "balloon", "--runtime", "native", "--stop-time", "0.02",
           "--step", "0.01", "--on-residual", "fail", "--set", "aero.reactions=0", "--set", "package.pitch0=0.05"]
    out = subprocess.run(cmd, capture_output=True, text=True)  # inconsistent start: hinge lower open
    # the package pitched about its top opens the hinge at its lower end (issue 19: bobs shared at the hinges)
    assert out.returncode == 1 and "hinge lower: residual" in out.stderr and "on_residual='fail'" in out.stderr
    out = subprocess.run([*cmd[:-6], "--on-residual", "warn", "--set", "aero.reactions=0", "--set",
                          "package.pitch0=0.05"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "hinge corrector (tol 1e-12 m): " in out.stdout + out.stderr and "above tol" in out.stdout + out.stderr


@pytest.mark.parametrize("name, stop", [("triple-pendulum", 2.0), ("tractor-semitrailer", 2.0)])
def test_refinement_never_triggers_at_defaults(name, stop):
    """The triple pendulum and the tractor-semitrailer at their defaults: no re-probe, no refined step, no step
    above tol; the largest residual is below tol. Beside it: twice the step still needs no refinement."""
    for step in (None, 2 * load(name).experiment.step):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Execution(load(name), stop_time=stop, step=step) as ex:
                ex.initialize()
                ex.run()
                df = ex.result()
                cost = dict(ex.algorithm.cost)
        rec = df.attrs["hinge"]
        assert rec and all(r["refined_steps"] == 0 and r["steps_above_tol"] == 0 for r in rec.values()), rec
        assert all(r["max_residual"] <= r["tol"] for r in rec.values()), rec
        if step is None:
            assert cost.get("reprobes", 0) == 0 and cost.get("refined_steps", 0) == 0, cost


@pytest.mark.long
@pytest.mark.parametrize("case, step", [("swing", 0.005), ("swing", 0.01), ("gust", 0.01)])
def test_balloon_acceptance_runs_to_the_end(case, step):
    """Issue 18 acceptance: the 0.05 rad swing (aero off) at 5 and 10 ms, and the report's gust with aero on
    at 10 ms, over 120 s: run to the end, every hinge gap <= 1e-9 m, nothing kept above tol."""
    from cosim.systems.balloon.report import gust_case

    par = SWING if case == "swing" else {**gust_case(), "aero.reactions": 1.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        df = cosim.simulate("balloon", step=step, parameters=par, runtime="native", progress=False)
    assert df.index[-1] == pytest.approx(120.0)
    assert gaps(df) <= 1e-9
    assert all(r["steps_above_tol"] == 0 and r["max_residual"] <= 1e-12 for r in df.attrs["hinge"].values())


# ----------------------------------------------------------------------------- property: random chains
LINK_FMUS = ("TriplePendulumLinkTop.fmu", "TriplePendulumLinkMid.fmu", "TriplePendulumLinkEnd.fmu")
MODELS = Path(__file__).resolve().parents[1] / "models"
DEEP_LINK = '''"""Chain link {i} of a property-test chain (the triple pendulum's link, one place further down)."""

from cosim_units.links import PendulumLink


class ChainLink{i}(PendulumLink):
    """Link {i} of a hanging chain: massless rod, bobs shared with its neighbours."""

    index = {i}
    lower_share_default = 0.5
    upper_share_default = 0.5
'''


@pytest.fixture(scope="module")
def deep_links(tmp_path_factory) -> tuple[str, ...]:
    """Links 4 and 5 (native builds of PendulumLink at chain positions 4 and 5, from a units folder outside
    the checkout), so that the random chains reach 5 links: the FMU paths for chain positions 1 to 5."""
    d = tmp_path_factory.mktemp("deep-links")
    src = d / "units"
    src.mkdir()
    shutil.copytree(MODELS / "cosim_units", src / "cosim_units", ignore=shutil.ignore_patterns("__pycache__"))
    for i in (4, 5):
        (src / f"chain_link{i}.py").write_text(DEEP_LINK.format(i=i))
    assert main(["build", "--native", "--models", str(src), "--out", str(d / "fmus")]) == 0
    deep = tuple(str(p) for p in sorted((d / "fmus").rglob("ChainLink[45].fmu")))
    assert len(deep) == 2, deep
    return (*LINK_FMUS, *deep)


def chain_toml(masses: list[float], lengths: list[float], angles: list[float], stop: float,
               links: tuple[str, ...] = LINK_FMUS) -> str:
    """A planar chain of len(masses) links (1 to len(links)) below a fixed pivot (the triple pendulum's units,
    links 4 and 5 from ``deep_links``): link i has length lengths[i], its lower bob masses[i], initial angle
    angles[i]; each bob is shared half and half by the two links meeting at it, the lowest link carries all of
    its bob. Step: the triple pendulum's."""
    n = len(masses)
    step = load("triple-pendulum").experiment.step
    out = [f'name = "chain{n}"', "[experiment]", f"stop_time = {stop}", f"step = {step}",
           'method = "constraint"', "extrapolation = 2", "[components.pivot]", 'fmu = "TriplePendulumPivot.fmu"']
    for i in range(n):
        above = {f'"link{j + 1}.{k}"': v for j in range(i) for k, v in
                 (("theta0", angles[j]), ("l", lengths[j]))}
        par = {"m": masses[i], "m_upper": masses[i - 1] if i else 1.0, "l": lengths[i], "theta0": angles[i],
               "lower_share": 1.0 if i == n - 1 else 0.5, **above}
        out += [f"[components.link{i + 1}]", f'fmu = "{links[i]}"',
                "parameters = { " + ", ".join(f"{k} = {v!r}" for k, v in par.items()) + " }"]
    for i in range(n):
        a = "pivot.pivot" if i == 0 else f"link{i}.bottom"
        out += ["[[hinges]]", f'name = "j{i}"', 'axes = ["x", "z"]', f'a = "{a}"', f'b = "link{i + 1}.top"']
    return "\n".join(out) + "\n"


def check_chain(tmp_path, masses, lengths, angles, stop=1.0, links: tuple[str, ...] = LINK_FMUS) -> str:
    """Run one chain; 'met' (every committed step at tol, gaps at most 1e-9 m) or 'reported' (the corrector
    stopped the run naming the hinge); anything else fails: no silent divergence."""
    path = tmp_path / f"chain{len(masses)}.toml"
    path.write_text(chain_toml(masses, lengths, angles, stop, links))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            df = cosim.simulate(load(path), runtime="native", progress=False)
    except SimulationError as exc:
        assert isinstance(exc.__cause__, HingeResidualError), str(exc)
        assert str(exc).startswith("hinge j") and "above tol" in str(exc)
        return "reported"
    rec = df.attrs["hinge"]
    assert df.index[-1] == pytest.approx(stop)
    assert all(r["steps_above_tol"] == 0 and r["max_residual"] <= r["tol"] for r in rec.values()), rec
    assert np.isfinite(df.to_numpy(dtype=float)).all()
    assert gaps(df) <= 1e-9
    return "met"


hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies


def _chains():
    n = st.integers(1, 5)
    return n.flatmap(lambda k: st.tuples(
        st.lists(st.floats(-1.5, 1.5), min_size=k, max_size=k),               # log10 bob mass: ratios to 1e3
        st.lists(st.floats(-1.0, float(np.log10(50.0))), min_size=k, max_size=k),  # log10 length 0.1..50 m
        st.lists(st.floats(-0.5, 0.5), min_size=k, max_size=k)))             # initial swing (rad)


def _property(tmp_path_factory, links, chain):
    logm, logl, angles = chain
    check_chain(tmp_path_factory.mktemp("c"), [10.0 ** x for x in logm], [10.0 ** x for x in logl], angles,
                links=links)


@hypothesis.settings(max_examples=6, deadline=None, derandomize=True)
@hypothesis.given(chain=_chains())
def test_random_chains_meet_tol_or_report(tmp_path_factory, deep_links, chain):
    """Random planar chains below a pivot (1 to 5 links, 2 to 6 bodies with the pivot; bob mass ratios to
    1e3, hence link inertia ratios m l^2 to about 1e9; lengths 0.1 to 50 m; swings up to 0.5 rad) at the
    triple pendulum's default step: every run meets the tolerance on every step or stops naming the hinge."""
    _property(tmp_path_factory, deep_links, chain)


@pytest.mark.long
@hypothesis.settings(max_examples=60, deadline=None)
@hypothesis.given(chain=_chains())
def test_random_chains_meet_tol_or_report_long(tmp_path_factory, deep_links, chain):
    _property(tmp_path_factory, deep_links, chain)


def test_extreme_chain_beside_the_property(tmp_path, deep_links):
    """Beside the random draws: the corners (mass ratio 1e3 both ways, 0.1 m under 50 m, 0.5 rad swings), and
    a five-link chain alternating them."""
    for masses, lengths, angles in (([1e-3, 1.0, 1.0], [50.0, 0.1, 50.0], [0.5, -0.5, 0.5]),
                                    ([1.0, 1e-3], [0.1, 50.0], [-0.5, 0.5]),
                                    ([1.0, 1e-3, 1.0, 1e-3, 1.0], [0.1, 50.0, 0.1, 50.0, 0.1],
                                     [0.5, -0.5, 0.5, -0.5, 0.5])):
        assert check_chain(tmp_path, masses, lengths, angles, links=deep_links) in ("met", "reported")
