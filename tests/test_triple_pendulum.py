"""Triple pendulum (issue 10): co-simulated chain against the monolithic Lagrangian reference; the paper's
published stability analysis reproduced from its equations as printed, and shown wrong.

Measured at delivery (default step H = 5 ms, 10 s; docs/models/triple-pendulum.md): trajectory error
relative to the amplitude 2.0e-8 from 0.01 rad and 7.3e-6 from 1 rad (order 4.0 between 10 ms and
5 ms); energy drift 2.1e-12 J and 1.0e-6 J; co-simulated frequencies within 9e-9 of the linear model;
python and native runtimes bit-identical.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim.systems.triple_pendulum import ENERGY, OMEGA, THETA, initial
from cosim.systems.triple_pendulum import reference as ref

G, L, M = 9.8, 1.0, 1.0


def cosim_vs_reference(theta1: float, runtime: str, stop_time: float = 10.0, step: float | None = None):
    df = cosim.simulate("triple-pendulum", stop_time=stop_time, step=step, parameters=initial((theta1, 0.0, 0.0)),
                        runtime=runtime)
    t = df.index.to_numpy(float)
    _, q, qd = ref.simulate((theta1, 0.0, 0.0), t_eval=t)
    co = df[list(THETA)].to_numpy(float).T
    amplitude = float(np.max(np.abs(q)))
    error = float(np.max(np.abs(co - q))) / amplitude
    energy = df[list(ENERGY)].sum(axis=1).to_numpy(float)
    return df, q, qd, error, energy


# ---------------------------------------------------------------------------------------------- equations
def test_sympy_equations_match_the_hand_derived_chain():
    """M(q) q'' = f(q, q') from sympy equals the hand-derived equal-mass, equal-length equations."""
    rng = np.random.default_rng(1)
    chain = ref.Chain()
    mass_f, force_f = ref._numeric(3)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        c = lambda i, j, q=q: math.cos(q[i] - q[j])  # noqa: E731
        s = lambda i, j, q=q: math.sin(q[i] - q[j])  # noqa: E731
        M_hand = np.array([[3, 2 * c(0, 1), c(0, 2)], [2 * c(0, 1), 2, c(1, 2)], [c(0, 2), c(1, 2), 1]])
        f_hand = -np.array([2 * s(0, 1) * qd[1] ** 2 + s(0, 2) * qd[2] ** 2 + 3 * G * math.sin(q[0]),
                            -2 * s(0, 1) * qd[0] ** 2 + s(1, 2) * qd[2] ** 2 + 2 * G * math.sin(q[1]),
                            -s(0, 2) * qd[0] ** 2 - s(1, 2) * qd[1] ** 2 + G * math.sin(q[2])])
        args = [*q, *qd, *chain.args()]
        assert np.allclose(np.asarray(mass_f(*args), float), M_hand, rtol=0, atol=1e-14)
        assert np.allclose(np.asarray(force_f(*args), float).ravel(), f_hand, rtol=0, atol=1e-12)
    Mlin, Klin = ref.linear_model_exact()
    assert np.array_equal(Mlin, [[3, 2, 1], [2, 2, 1], [1, 1, 1]])
    assert np.allclose(Klin, np.diag([3 * G, 2 * G, G]), rtol=0, atol=1e-14)


def test_correct_linear_modes():
    """omega^2 l / g = 0.415775, 2.294280, 6.289945 (roots of det(K - lambda M) = 0); purely imaginary roots."""
    modes = ref.modes()
    w2 = np.array([m["omega_rad_s"] for m in modes]) ** 2 * L / G
    print("omega^2 l/g:", w2, "f (Hz):", [m["frequency_hz"] for m in modes])
    assert np.allclose(w2, [0.4157745568, 2.2942803603, 6.2899450829], rtol=1e-9)  # l^3 - 9 l^2 + 18 l - 6
    assert [round(m["frequency_hz"], 6) for m in modes] == [0.321264, 0.754669, 1.249559]
    roots = ref.correct_roots()
    assert np.max(np.abs(roots.real)) < 1e-12
    assert all(set(m) >= {"frequency_hz", "period_s", "damping_ratio", "label"} for m in modes)


# ---------------------------------------------------------------------------------------------- the paper
def test_paper_roots_reproduced_from_its_equations_as_printed():
    """(41) and (43) give the published roots (44); (42) as printed does not (lambda for lambda^2)."""
    roots = ref.paper_roots(as_printed="43")
    eig = np.linalg.eigvals(ref.paper_jacobian())
    eig = eig[np.lexsort((eig.imag, eig.real))]
    assert np.allclose(roots, eig, atol=1e-9)  # (43) is det(J - lambda I) of (41)
    published = ref.PAPER_ROOTS_44[np.lexsort((ref.PAPER_ROOTS_44.imag, ref.PAPER_ROOTS_44.real))]
    print("paper roots from (43):", np.round(roots, 5))
    assert np.array_equal(np.round(roots, 3), published)  # to the three printed decimals
    assert np.max(np.abs(ref.paper_roots(as_printed="42") - published)) > 0.5
    # its "instability": real parts up to +0.42 1/s, from the velocity coupling C, whose symmetric part
    # (the part doing work) is not zero; the correct model has none and its roots are +- i omega
    assert roots.real.max() == pytest.approx(0.42050805, abs=1e-7)
    assert np.linalg.norm(ref.paper_energy_rate_matrix()) > 0.5


def test_paper_table_1_comes_from_its_model_not_from_the_pendulum():
    """Table 1 (theta_1 = 0.01 rad) is the solution of (34)-(39); the real chain differs by a factor 3."""
    for t, row in ref.PAPER_TABLE_1.items():
        _, u = ref.paper_simulate(t_eval=np.array([0.0, t]))
        got = u[:, -1]
        for k in (0, 1, 3, 4):  # u1, u2, u4, u5 reproduced to the printed digits; u3, u6 within 7 %
            assert got[k] == pytest.approx(row[k], rel=2e-3), (t, k)
        for k in (2, 5):
            assert got[k] == pytest.approx(row[k], rel=0.07), (t, k)
    _, q, qd = ref.simulate((0.01, 0, 0), t_eval=np.array([0.0, 0.01]))
    assert qd[0, -1] == pytest.approx(-2.937e-3, rel=1e-3)  # theta_1'' (0) = -3 g theta_1 / l, not -g theta_1 / l
    _, u = ref.paper_simulate(t_eval=np.array([0.0, 10.0]))
    _, q, _ = ref.simulate((0.01, 0, 0), t_eval=np.linspace(0, 10, 2001))
    print(f"|theta| at 10 s: paper model {np.max(np.abs(u[:3, -1])):.3f} rad, pendulum max {np.max(np.abs(q)):.4f}")
    assert np.max(np.abs(u[:3, -1])) > 0.3  # the paper's model grows 30x in 10 s
    assert np.max(np.abs(q)) < 0.016  # the pendulum's angles stay bounded by energy


# ---------------------------------------------------------------------------------------------- co-simulation
@pytest.mark.parametrize("theta1, bound_err, bound_drift", [(0.01, 1e-7, 1e-8), (1.0, 2e-5, 1e-6)])
def test_cosim_matches_monolithic_and_conserves_energy(native_fmus, theta1, bound_err, bound_drift):
    """Native FMUs at the default step, 10 s: error <= 1e-4 of the amplitude (measured 2.0e-8 / 7.3e-6),
    energy drift relative to the energy above the hanging rest (measured 1.4e-9 / 7.7e-8)."""
    df, q, qd, error, energy = cosim_vs_reference(theta1, "native")
    assert df.attrs["step"] == pytest.approx(5e-3)
    e_ref = ref.Chain().energy(q[:, 0], qd[:, 0])
    excitation = e_ref - (-6 * M * G * L)
    drift = float(np.max(np.abs(energy - energy[0])))
    gap = max(float(df[f"hinge.{h}.gap"].abs().max()) for h in ("pivot", "joint1", "joint2"))
    print(f"theta1 = {theta1} rad: error/amplitude {error:.3e}, energy drift {drift:.3e} J "
          f"({drift / excitation:.2e} of {excitation:.4g} J), max hinge gap {gap:.1e} m")
    assert energy[0] == pytest.approx(e_ref, abs=1e-12)
    assert error < 1e-4 and error < bound_err
    assert drift / excitation < bound_drift
    assert gap < 1e-10
    assert all(h["mode"] == "constraint" for h in df.attrs["hinges"].values())


def test_cosim_fourth_order_in_the_step(native_fmus):
    """From 1 rad over 10 s: 10 ms -> 5 ms divides the error by about 16 (measured 1.16e-4 -> 7.25e-6)."""
    e10 = cosim_vs_reference(1.0, "native", step=1e-2)[3]
    e5 = cosim_vs_reference(1.0, "native", step=5e-3)[3]
    order = math.log2(e10 / e5)
    print(f"error 10 ms {e10:.3e}, 5 ms {e5:.3e}, order {order:.2f}")
    assert 3.7 < order < 4.3


def test_runtimes_agree(native_fmus):
    """The python and native FMUs give the same results (2 s from 1 rad; measured bit-identical)."""
    runs = {rt: cosim.simulate("triple-pendulum", stop_time=2.0, parameters=initial((1.0, 0, 0)), runtime=rt)
            for rt in ("python", "native")}
    diff = float((runs["python"] - runs["native"]).abs().max().max())
    print("max |python - native|:", diff)
    assert diff <= 1e-12
    assert runs["native"].attrs["runtime"] == "native"


@pytest.mark.long
@pytest.mark.parametrize("theta1", [0.01, 1.0])
def test_python_runtime_matches_monolithic(theta1):
    """The pythonfmu FMUs over 10 s (about 17 s of wall time each)."""
    _, _, _, error, _ = cosim_vs_reference(theta1, "python")
    print(f"python runtime, theta1 = {theta1}: error/amplitude {error:.3e}")
    assert error < 1e-4


def _check_modes(identified: list[dict]) -> None:
    reference = ref.modes()
    assert len(identified) == 3
    for a, b in zip(reference, identified):
        rel = b["frequency_hz"] / a["frequency_hz"] - 1.0
        sa, sb = np.array(a["shape"]), np.array(b["shape"])
        mac = float(np.dot(sa, sb) ** 2 / (np.dot(sa, sa) * np.dot(sb, sb)))
        print(f"{a['label']}: {a['frequency_hz']:.9f} Hz, co-simulated {b['frequency_hz']:.9f} Hz "
              f"(rel {rel:+.2e}), damping ratio {b['damping_ratio']:+.1e}, MAC {mac:.12f}")
        assert abs(rel) < 1e-3  # 0.1 % (measured < 1e-8)
        assert abs(b["damping_ratio"]) < 1e-6
        assert mac > 1 - 1e-9


def test_cosim_modes_match_linear_model(native_fmus):
    """Modes identified from six co-simulated free responses (native FMUs) against the linear model."""
    from cosim.systems.triple_pendulum.modes import cosim_modes

    _check_modes(cosim_modes(runtime="native"))


@pytest.mark.long
def test_cosim_modes_python_runtime():
    from cosim.systems.triple_pendulum.modes import cosim_modes

    _check_modes(cosim_modes(runtime="python"))


def test_scenario_parameters_and_omega_outputs(native_fmus):
    """Initial angles and rates through the aliases start the chain consistent (hinge gaps 0 at t0)."""
    df = cosim.simulate("triple-pendulum", stop_time=0.05, parameters=initial((0.3, -0.2, 0.5), (0.1, 0.2, -0.3)),
                        runtime="native")
    first = df.iloc[0]
    assert [first[c] for c in THETA] == pytest.approx([0.3, -0.2, 0.5], abs=1e-15)
    assert [first[c] for c in OMEGA] == pytest.approx([0.1, 0.2, -0.3], abs=1e-15)
    assert max(first[f"hinge.{h}.gap"] for h in ("pivot", "joint1", "joint2")) < 1e-15
    t = df.index.to_numpy(float)
    _, q, _ = ref.simulate((0.3, -0.2, 0.5), (0.1, 0.2, -0.3), t_eval=t)
    assert np.max(np.abs(df[list(THETA)].to_numpy(float).T - q)) < 1e-9


def test_paper_figures_2_and_3_from_the_cosimulation(native_fmus, tmp_path):
    """The paper's Fig. 2(d)-(g) and Fig. 3 (angular velocities, phase portraits) from the co-simulation beside
    the monolithic reference, 1 s: the angular velocities agree within 1e-6 of their amplitude from 0.01 rad
    (measured 3.5e-8 over 10 s) and 1e-4 from 1 rad (7.3e-6); the figure is written."""
    from cosim.systems.triple_pendulum.report import paper_figures, trajectories

    traj = trajectories(stop_time=1.0, runtime="native")
    assert max(traj[0.01]["omega_error_over_amplitude"]) < 1e-6
    assert max(traj[1.0]["omega_error_over_amplitude"]) < 1e-4
    path = paper_figures(traj[0.01], tmp_path / "fig2-3.png")
    assert path.stat().st_size > 20_000
