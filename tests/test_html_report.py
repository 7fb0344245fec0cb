"""HTML reports (cosim.report_html, --html) opened in a real headless Chromium (tests/browser.py).

The browser tests skip, with the reason, where no playwright or no Chromium executable is found; the rest
(decimation, CLI options, file content) runs everywhere. Screenshots go to tests/output/.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from browser import OUTPUT, launch, skip_reason

import cosim
from cosim.describe.checks import Overrides
from cosim.report.html.decimate import envelope, envelope_indices

pytest.importorskip("plotly", reason="HTML reports need plotly (pip install -e '.[html]')")


# ------------------------------------------------------------------------------------- decimation (no browser)
def test_envelope_keeps_every_bucket_extreme_and_the_end_points():
    rng = np.random.default_rng(3)
    n, buckets = 100_003, 500
    y = rng.normal(size=n)
    y[[17, 50_000, n - 2]] = [40.0, -55.0, 33.0]  # isolated peaks, one in the short last bucket
    y[1234] = np.nan
    t = np.arange(n) * 1e-3
    x, kept = envelope(t, y, buckets)
    assert len(kept) <= 2 * buckets + 2 and np.all(np.diff(x) > 0)
    assert np.nanmax(kept) == 40.0 and np.nanmin(kept) == -55.0 and 33.0 in kept
    assert x[0] == t[0] and x[-1] == t[-1]
    k = -(-n // buckets)
    idx = set(envelope_indices(y, buckets).tolist())
    for b in range(0, n, k):  # each bucket's own min and max are kept samples
        seg = y[b:b + k]
        assert b + int(np.nanargmin(seg)) in idx and b + int(np.nanargmax(seg)) in idx


def test_envelope_leaves_short_series_whole():
    y = np.sin(np.arange(3000.0))
    assert np.array_equal(envelope_indices(y, 2000), np.arange(3000))


# ------------------------------------------------------------------------------------- run report in Chromium
@pytest.fixture(scope="module")
def browser():
    reason = skip_reason()
    if reason:
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    try:
        driver = sync_playwright().start()
    except Exception as exc:  # noqa: BLE001 - playwright's driver did not start: a reason to skip, said
        pytest.skip(f"playwright's driver did not start: {str(exc).splitlines()[0]}")
    try:
        b = launch(driver)
    except BaseException:  # the skip of a browser that will not start: the driver goes too
        driver.stop()
        raise
    yield b
    b.close()
    driver.stop()


def open_page(browser, path, name: str):
    """The report at ``path`` opened from the file, every figure drawn; the console errors collected."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.set_default_timeout(120_000)  # a loaded machine: plotly.js (4.8 MB) alone may take 20 s to start
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: errors.append(f"network request {r.url}") if not r.url.startswith(
        ("file:", "data:", "blob:", "about:")) else None)
    page.goto(path.resolve().as_uri())
    page.wait_for_function("window.cosimRendered !== undefined")
    OUTPUT.mkdir(exist_ok=True)
    shot = OUTPUT / f"{name}.png"
    page.screenshot(path=str(shot), full_page=False)
    print(f"screenshot: {shot}")
    assert shot.stat().st_size > 10_000
    return page, errors


@pytest.fixture(scope="module")
def quarter_car_run(tmp_path_factory):
    df = cosim.simulate("quarter-car", stop_time=0.5, progress=False,
                        parameters=Overrides({"road.frequency": 3.0}, "--set"))
    path = cosim.report_html(df, tmp_path_factory.mktemp("html") / "run.html")
    return df, path


def cells(page, table_id: str) -> list[list[dict]]:
    return page.eval_on_selector_all(
        f"#{table_id} tbody tr",
        "rows => rows.map(r => Array.from(r.cells).map(c => ({text: c.textContent, value: c.dataset.value})))")


@pytest.fixture(scope="module")
def run_page(browser, quarter_car_run):
    """The run report opened once, first screen drawn (the zoom test, first, draws the rest)."""
    page, errors = open_page(browser, quarter_car_run[1], "run-report")
    yield page, errors
    page.close()


def test_zooming_one_plot_zooms_the_linked_ones(run_page):
    """A mouse drag on one drawn figure zooms the other drawn ones, and the figures drawn later (scrolled to)
    start at the same range."""
    page, errors = run_page
    ranges = ("() => Array.from(document.querySelectorAll('div.timeseries')).map(d => d.classList.contains('drawn') "
              "? d._fullLayout.xaxis.range : null)")
    target = page.locator("div.timeseries").nth(1)
    target.scroll_into_view_if_needed()  # drawn as it comes near the screen
    page.wait_for_function("document.querySelectorAll('div.timeseries')[1].classList.contains('drawn')")
    before = page.evaluate(ranges)
    box = target.locator("rect.nsewdrag").first.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 0.3 * box["width"], y)  # a real drag: box zoom on the x axis
    page.mouse.down()
    page.mouse.move(box["x"] + 0.45 * box["width"], y + 2, steps=8)
    page.mouse.move(box["x"] + 0.6 * box["width"], y + 3, steps=8)
    page.mouse.up()
    page.wait_for_timeout(300)
    page.evaluate("window.cosimDrawAll()")
    after = page.evaluate(ranges)
    assert None not in after
    lo, hi = after[1]
    assert before[1][0] < lo < hi < before[1][1]
    assert (hi - lo) == pytest.approx(0.3 * (before[1][1] - before[1][0]), rel=0.1)
    for r in after:
        assert r == pytest.approx([lo, hi], rel=1e-9)
    page.screenshot(path=str(OUTPUT / "run-report-zoomed.png"))
    assert errors == []


def test_run_report_loads_offline_and_draws_every_plot(run_page, quarter_car_run):
    df, _ = quarter_car_run
    page, errors = run_page
    page.evaluate("window.cosimDrawAll()")
    assert errors == []
    components = sorted({c.split(".")[0] for c in df.columns})
    assert page.locator("div.timeseries").count() == len(components)
    # every figure has drawn one SVG line per variable of its component
    drawn = page.eval_on_selector_all("div.timeseries", "ds => ds.map(d => d.querySelectorAll("
                                                        "'.scatterlayer .trace').length)")
    assert sorted(drawn) == sorted(sum(c.split(".")[0] == k for c in df.columns) for k in components)
    # the system diagram (cosim.report.diagram), inline: one box per component of the scenario
    boxes = page.eval_on_selector_all("#diagram svg g.component", "gs => gs.map(g => g.dataset.name)")
    assert sorted(boxes) == sorted(cosim.load("quarter-car").components)
    lines = page.eval_on_selector_all("div.timeseries .scatterlayer path.js-line",
                                      "ps => ps.map(p => (p.getAttribute('d') || '').split(/[ML]/).length - 1)")
    assert len(lines) == len(df.columns) and min(lines) > 10  # each a drawn polyline


def test_run_report_numbers_equal_the_dataframe(run_page, quarter_car_run):
    df, _ = quarter_car_run
    page, _ = run_page
    stats = {r[1]["text"]: r for r in cells(page, "stats-table")}
    assert set(stats) == set(df.columns)
    for c in df.columns:
        y = df[c].to_numpy(dtype=float)
        want = [y.min(), y.max(), y[-1], float(np.sqrt(np.mean(y * y)))]
        got = [float(cell["value"]) for cell in stats[c][3:7]]
        assert got[:3] == want[:3], c  # exact: repr round-trips
        assert got[3] == pytest.approx(want[3], rel=1e-12), c
        assert [cell["text"] for cell in stats[c][3:7]] == [f"{v:.9g}" for v in got]
        assert stats[c][2]["text"] == df.attrs["units"][c]
    params = {r[0]["text"]: r for r in cells(page, "parameters-table")}
    assert float(params["road.frequency"][1]["value"]) == 3.0 and params["road.frequency"][3]["text"] == "--set"
    assert params["road.amplitude"][3]["text"] == "scenario" and params["road.frequency"][2]["text"] == "Hz"
    assert any(r[3]["text"] == "default" for r in params.values())
    eq = {r[0]["text"]: float(r[1]["value"]) for r in cells(page, "equilibrium-table")}
    assert eq == df.attrs["equilibrium"]
    run = {r[0]["text"]: r[1] for r in cells(page, "run-table")}
    assert float(run["macro step [s]"]["value"]) == df.attrs["step"]
    assert float(run["wall time [s]"]["value"]) == df.attrs["wall_time_s"] > 0
    # the plotted line reaches the data's extremes (decimation keeps peaks)
    top = page.evaluate("""() => Array.from(document.querySelectorAll('div.timeseries')).flatMap(d =>
        d._fullData.map(t => { const y = Array.from(t.y); return [t.name, Math.max(...y), Math.min(...y)]; }))""")
    for name, hi, lo in top:
        c = name.split(" [")[0]
        assert (hi, lo) == (df[c].max(), df[c].min()), c


# ------------------------------------------------------------------------------------- CLI
def cosim_cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_cli_run_html_writes_the_report(built_fmus, tmp_path):
    out = tmp_path / "r.html"
    p = cosim_cli("run", "quarter-car", "--stop-time", "0.2", "--set", "road.amplitude=0.02", "--html", str(out))
    assert p.returncode == 0, p.stderr
    assert f"wrote {out}" in p.stderr + p.stdout
    text = out.read_text()
    assert text.count("Plotly.newPlot") == 1  # plotly.js once, one drawing loop
    assert "road.amplitude" in text and "--set" in text


def test_cli_html_refuses_a_bad_path_before_running(tmp_path):
    p = cosim_cli("run", "quarter-car", "--html", str(tmp_path / "r.txt"))
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0
    assert "--html" in p.stderr and ".html" in p.stderr


# ------------------------------------------------------------------------------------- sweep and modes reports
@pytest.fixture(scope="module")
def sweep_summary(tmp_path_factory, built_fmus):
    """A 2 x 2 grid of the oscillator chain, two runs failing (a mass out of its range)."""
    out = tmp_path_factory.mktemp("sweep")
    df = cosim.sweep("oscillator-chain", grid={"mass1.m": [1.0, -1.0], "mass2.k": [100.0, 200.0]},
                     metrics=["mass1.x:max", "mass2.v:rms"], workers=1, out=out, stop_time=0.5, progress=False)
    return df, cosim.report_html(df, out / "report.html")


@pytest.mark.long  # a sweep and a page load: ~40 s on a loaded machine
def test_sweep_report_table_sorts_plots_and_failed_runs(browser, sweep_summary):
    df, path = sweep_summary
    page, errors = open_page(browser, path, "sweep-report")
    page.evaluate("window.cosimDrawAll()")
    assert errors == []
    # 2 metrics x 2 parameters scatter plots and one heat map per metric, each drawn
    assert page.locator("div.scatter .scatterlayer .trace").count() == 4
    assert page.locator("div.heatmap .heatmaplayer .hm").count() == 2
    rows = {int(r[0]["value"]): r for r in cells(page, "summary-table")}
    assert sorted(rows) == df["run"].tolist()
    heads = page.eval_on_selector_all("#summary-table th", "hs => hs.map(h => h.textContent)")
    for _, r in df.iterrows():
        got = rows[int(r["run"])]
        assert got[heads.index("status")]["text"] == r["status"]
        assert float(got[heads.index("warnings")]["value"]) == r["warnings"] == 0  # the runs' warnings counted
        for m in ("mass1.x:max", "mass2.v:rms", "mass1.m"):
            want = r[m]
            text = got[heads.index(m)]["value"]
            assert (text == "nan" and np.isnan(want)) or float(text) == want, (r["run"], m)
    failed = df[df["status"] != "ok"]
    causes = {int(r[0]["value"]): r[-1]["text"] for r in cells(page, "failed-table")}
    assert causes == {int(r["run"]): r["error"].splitlines()[0] for _, r in failed.iterrows()} and len(causes) == 2
    assert all("mass1.m" in c for c in causes.values())
    # sorting: a click on the metric's heading orders the rows by it (failed runs, without a value, last)
    page.locator("#summary-table th", has_text="mass1.x:max").click()
    col = heads.index("mass1.x:max")
    order = [r[col]["value"] for r in cells(page, "summary-table")]
    ok = sorted(df.loc[df["status"] == "ok", "mass1.x:max"].tolist())
    assert [float(v) for v in order[:len(ok)]] == ok
    page.close()


@pytest.mark.long  # identification runs and a page load: ~45 s on a loaded machine
def test_modes_report_pairs_cosim_with_monolithic(browser, built_fmus, tmp_path):
    out = tmp_path / "modes.html"
    p = cosim_cli("modes", "oscillator-chain", "--json", "--html", str(out))
    assert p.returncode == 0, p.stderr
    import json

    res = json.loads(p.stdout)
    page, errors = open_page(browser, out, "modes-report")
    page.evaluate("window.cosimDrawAll()")
    assert errors == []
    assert page.locator("div.modes .scatterlayer .trace").count() == 2
    rows = cells(page, "modes-table")
    assert len(rows) == len(res["monolithic"])
    for r, m in zip(rows, res["monolithic"]):
        assert float(r[0]["value"]) == m["frequency_hz"]
    osc = [r for r in rows if r[2]["text"] == "oscillatory"]
    assert len(osc) == 2
    for r in osc:  # co-simulated frequency within 1e-4 of the monolithic model's (the text report's pairing)
        assert float(r[6]["value"]) < 1e-4
        assert float(r[3]["value"]) in [c["frequency_hz"] for c in res["cosim"]]
    page.close()


@pytest.mark.long  # a 2 s tractor-semitrailer report and a page load
def test_cli_report_html_holds_the_text_and_its_figures(browser, built_fmus, tmp_path):
    out = tmp_path / "report.html"
    p = cosim_cli("report", "tractor-semitrailer", "--stop-time", "2", "--set", "vehicle.speed=15", "--no-plot",
                  "--html", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    page, errors = open_page(browser, out, "system-report")
    assert errors == []
    assert page.inner_text("#report-text").strip() == p.stdout.replace(f"wrote {out}", "").strip()
    sizes = page.eval_on_selector_all("img.report-figure", "is => is.map(i => i.naturalWidth)")
    assert len(sizes) >= 2 and min(sizes) > 100  # the report's PNGs, decoded from the page itself
    settings = {r[0]["text"]: r for r in cells(page, "settings-table")}
    assert float(settings["vehicle.speed"][1]["value"]) == 15.0 and settings["vehicle.speed"][2]["text"] == "--set"
    assert not (tmp_path / "results").exists()  # --no-plot: the figures went to a scratch folder only
    page.close()


@pytest.mark.long  # a sweep through the CLI
def test_cli_sweep_writes_dir_report_html_by_default(built_fmus, tmp_path):
    p = cosim_cli("sweep", "oscillator-chain", "--grid", "mass1.m=1,2", "--metric", "mass1.x:max",
                  "--stop-time", "0.2", "--workers", "1", "--out", str(tmp_path / "sw"))
    assert p.returncode == 0, p.stderr
    text = (tmp_path / "sw" / "report.html").read_text()
    assert 'id="summary-table"' in text and "mass1.x:max against mass1.m" in text


@pytest.mark.long  # the triple pendulum's sympy-derived linear model (~30 s) and a page load
def test_modes_report_animates_the_triple_pendulum_mode_shapes(browser, built_fmus, tmp_path):
    import json
    import math

    out = tmp_path / "tp.html"
    p = cosim_cli("modes", "triple-pendulum", "--no-cosim", "--json", "--html", str(out))
    assert p.returncode == 0, p.stderr
    modes = [m for m in json.loads(p.stdout)["monolithic"] if m.get("shape")]
    assert len(modes) == 3
    page, errors = open_page(browser, out, "modes-shapes")
    page.evaluate("window.cosimDrawAll()")
    assert errors == []
    figs = page.locator("div.mode-shape")
    assert figs.count() == 3
    frames = page.eval_on_selector_all("div.mode-shape", "ds => ds.map(d => d._transitionData._frames.length)")
    assert frames == [24, 24, 24]
    # frame 6 = a quarter period: the chain at 0.3 * shape; bob k at sum_i<=k l sin(theta_i), -sum l cos(theta_i)
    for j, m in enumerate(modes):
        xs, ys = page.evaluate(f"""() => {{ const f = document.querySelectorAll('div.mode-shape')[{j}]
            ._transitionData._frames[6].data[0]; return [Array.from(f.x), Array.from(f.y)]; }}""")
        theta = [0.3 * s for s in m["shape"]]
        assert xs[-1] == pytest.approx(sum(math.sin(t) for t in theta), abs=1e-12)  # l = 1 m
        assert ys[-1] == pytest.approx(-sum(math.cos(t) for t in theta), abs=1e-12)
    # play moves the drawn chain
    first = figs.nth(0)
    first.scroll_into_view_if_needed()
    start = page.evaluate("() => Array.from(document.querySelectorAll('div.mode-shape')[0]._fullData[0].x)")
    first.locator(".updatemenu-button").first.click()
    page.wait_for_timeout(400)
    moved = page.evaluate("() => Array.from(document.querySelectorAll('div.mode-shape')[0]._fullData[0].x)")
    assert moved != start
    page.screenshot(path=str(OUTPUT / "modes-shapes-playing.png"))
    page.close()


# ------------------------------------------------------------------ mode shapes of the vehicle and the balloon
def _tractor():
    from cosim.systems import tractor_semitrailer as ts
    from cosim.systems.tractor_semitrailer import reference as ref
    from cosim.systems.tractor_semitrailer import side_view

    return ts, ref, side_view


def test_tractor_side_view_at_rest_is_the_layout_of_the_parameters():
    ts, ref, side_view = _tractor()
    p = ref.TractorParams.from_json()
    names = list(side_view.layout(p))
    for settings, R in (({}, p.R), ({"vehicle.R": 4.5}, 4.5)):  # a setting reaches the drawing
        drawn = dict(zip(names, ts.geometry([0.0] * 6, parameters=settings)))
        H, r = 1.25, side_view.TYRE_RADIUS  # the data file's fifth wheel: CG heights H - S = 1.175, H + T = 2.125
        assert drawn["kingpin"][0] == pytest.approx([-R], abs=1e-12) and drawn["kingpin"][1] == pytest.approx([H])
        for axle, x in (("front_axle", p.L), ("rear_axle", -p.N), ("trailer_axle", -(R + p.P + p.Q))):
            assert drawn[axle][0] == pytest.approx([x], abs=1e-12) and drawn[axle][1] == pytest.approx([r], abs=1e-12)
            xs, zs = map(np.array, drawn[f"{axle} tyre"])
            assert np.hypot(xs - x, zs - r) == pytest.approx(r, abs=1e-12) and zs.min() == pytest.approx(0, abs=1e-12)
        bed = [z for z in drawn["trailer body"][1] if z < H + 1.0]  # the trailer's floor at the kingpin
        assert bed == pytest.approx([H] * len(bed), abs=1e-12) and len(bed) == 3
        assert max(drawn["trailer body"][0]) > -R and min(drawn["trailer body"][0]) < -(R + p.P + p.Q)  # spans both
        assert drawn["road"][1] == [0.0, 0.0]


def test_tractor_mode_shapes_solve_the_linear_model_and_the_bounce_moves_the_bodies_up():
    ts, ref, side_view = _tractor()
    p = ref.TractorParams.from_json()
    M, C, K, _ = ref.matrices(p)
    modes = ts.linear_modes()
    assert len(modes) == 6 and all(len(m["shape"]) == len(m["shape_imag"]) == 6 for m in modes)
    for m in modes:  # (beta^2 M + beta C + K) q = 0, beta = -zeta |beta| + i omega_d
        wd, zeta = 2 * np.pi * m["frequency_hz"], m["damping_ratio"]
        beta = complex(-zeta * wd / np.sqrt(1 - zeta ** 2), wd)
        q = np.array(m["shape"]) + 1j * np.array(m["shape_imag"])
        assert np.linalg.norm((beta ** 2 * M + beta * C + K) @ q) < 1e-9 * np.linalg.norm(K @ q)
    bounce = next(m for m in modes if m["label"] == "mostly tractor.z")  # 1.93 Hz
    names = list(side_view.layout(p))
    rest = dict(zip(names, ts.geometry([0.0] * 6)))
    moved = dict(zip(names, ts.geometry([0.1 * s for s in bounce["shape"]])))
    x1, x3, x4, x5, th1, th2 = (0.1 * s for s in bounce["shape"])
    d = {k: (np.subtract(moved[k][0], rest[k][0]), np.subtract(moved[k][1], rest[k][1])) for k in names}
    want = [x1 - x * th1 for x in rest["tractor body"][0]]  # (II-7): X1 - a theta1, theta1 + nose down
    assert d["tractor body"][1] == pytest.approx(want, abs=1e-12)
    # bounce with some pitch (-0.31 rad/m): the body moves mostly up, 4.3 times more than fore-aft
    assert np.mean(np.abs(d["tractor body"][1])) > 3 * np.mean(np.abs(d["tractor body"][0]))
    assert d["tractor body"][0] - d["tractor body"][0][0] == pytest.approx(
        [(z - rest["tractor body"][1][0]) * th1 for z in rest["tractor body"][1]], abs=1e-12)
    for axle, xq in (("front_axle", x3), ("rear_axle", x4), ("trailer_axle", x5)):
        assert d[axle][1] == pytest.approx([xq], abs=1e-12)
        assert d[f"{axle} tyre"][1] == pytest.approx([xq] * len(d[f"{axle} tyre"][1]), abs=1e-12)
    # the trailer (a rigid body: dz linear in x) meets the tractor at the kingpin (II-6a)
    xs, dz = np.array(rest["trailer body"][0]), d["trailer body"][1]
    slope = (dz[1] - dz[2]) / (xs[1] - xs[2]) if xs[1] != xs[2] else (dz[0] - dz[2]) / (xs[0] - xs[2])
    at_kingpin = dz[2] + slope * (-p.R - xs[2])
    assert at_kingpin == pytest.approx(d["kingpin"][1][0], abs=1e-12) == pytest.approx(x1 + p.R * th1, abs=1e-12)
    assert slope == pytest.approx(-th2, abs=1e-12)
    assert d["road"][1] == pytest.approx([0, 0], abs=0)


def test_balloon_chain_at_rest_is_the_layout_of_the_parameters():
    from cosim.systems.balloon import chain_view
    from cosim.systems.balloon.reference import BalloonParams

    p = BalloonParams.default()
    (cx, cz), (xs, zs) = chain_view.draw(p, [0.0] * 5)
    r0, (c1, c2, c3) = p.derived["radius"], p.cables
    assert np.hypot(cx, cz) == pytest.approx(r0, abs=1e-12)
    assert xs == pytest.approx([0.0] * 4, abs=1e-12)
    assert zs == pytest.approx([-r0, -c1, -c1 - c2, -c1 - c2 - c3], abs=1e-12)
    # the chain swung by pitch1 = 0.2 rad alone: every bob on the cable's line, the balloon in place
    (cx, cz), (xs, zs) = chain_view.draw(p, [0.0, 0.0, 0.2, 0.0, 0.0])
    assert np.mean(cx[:-1]) == pytest.approx(0, abs=1e-9) and xs[1] == pytest.approx(-c1 * np.sin(0.2), abs=1e-12)
    assert xs[3] - xs[1] == pytest.approx(0, abs=1e-12) and zs[3] - zs[1] == pytest.approx(-c2 - c3, abs=1e-12)


@pytest.mark.long  # the balloon's sympy Lagrangian (~30 s)
def test_balloon_mode_shapes_bounce_lifts_the_chain_and_pendulation_swings_it():
    from cosim.systems import balloon
    from cosim.systems.balloon import chain_view, reference

    modes = {m["label"]: m for m in balloon.linear_modes() if m.get("shape")}
    assert sorted(modes) == ["bounce", "pendulation x-z 1", "pendulation x-z 2", "pendulation x-z 3"]
    p = balloon.params(balloon.MODES_DEFAULTS)
    M, C, K = reference.matrices(p)
    idx = [reference.COORDS.index(n) for n in chain_view.XZ]
    for m in modes.values():  # (K - omega^2 M) q = 0 over (x, z, pitch1..3): no damping in the first approximation
        q = np.array(m["shape"]) + 1j * np.array(m["shape_imag"])
        w = 2 * np.pi * m["frequency_hz"]
        A = K[np.ix_(idx, idx)] - w ** 2 * M[np.ix_(idx, idx)]
        assert np.linalg.norm(A @ q) < 1e-9 * np.linalg.norm(K[np.ix_(idx, idx)] @ q)
        assert np.max(np.abs(chain_view._points(p, q))) == pytest.approx(1.0, abs=1e-12)  # 1 m at the most
    rest = balloon.geometry([0.0] * 5)
    up = balloon.geometry([5.0 * s for s in modes["bounce"]["shape"]])
    for (x0, z0), (x1, z1) in zip(rest, up):  # every point 5 m up, none sideways
        assert np.subtract(z1, z0) == pytest.approx([5.0] * len(z0), abs=1e-9)
        assert np.subtract(x1, x0) == pytest.approx([0.0] * len(x0), abs=1e-9)
    swing = balloon.geometry([5.0 * s for s in modes["pendulation x-z 1"]["shape"]])
    dx, dz = np.subtract(swing[1][0], rest[1][0]), np.subtract(swing[1][1], rest[1][1])
    # 5 m at the point that moves most, to the drawing's exact sin(pitch) (1.4e-3 off the linear scale); the
    # lift is second order, r (1 - cos pitch): 0.28 m at the gondola
    assert np.max(np.abs(dx)) == pytest.approx(5.0, rel=3e-3) and np.max(np.abs(dz)) < 0.1 * np.max(np.abs(dx))
    assert np.all(dz > 0)


@pytest.mark.long  # the monolithic models (the balloon's Lagrangian ~30 s) and a page load each
@pytest.mark.parametrize("scenario,count", [("tractor-semitrailer", 6), ("balloon", 4)])
def test_modes_report_animates_the_vehicle_and_balloon_mode_shapes(browser, built_fmus, tmp_path, scenario, count):
    import json

    from cosim.describe.registry import lookup

    out = tmp_path / "m.html"
    p = cosim_cli("modes", scenario, "--no-cosim", "--json", "--html", str(out))
    assert p.returncode == 0, p.stderr
    modes = [m for m in json.loads(p.stdout)["monolithic"] if m.get("shape")]
    assert len(modes) == count
    geometry = lookup(scenario, "geometry")
    page, errors = open_page(browser, out, f"modes-shapes-{scenario}")
    page.evaluate("window.cosimDrawAll()")
    assert errors == []
    figs = page.locator("div.mode-shape")
    assert figs.count() == count
    frames = page.eval_on_selector_all("div.mode-shape", "ds => ds.map(d => d._transitionData._frames.length)")
    assert frames == [24] * count
    amplitude = geometry.amplitude
    for j, m in enumerate(modes):  # frame 6, a quarter period: the system drawn at amplitude * Re(shape)
        got = page.evaluate(f"""() => document.querySelectorAll('div.mode-shape')[{j}]._transitionData._frames[6]
            .data.map(d => [Array.from(d.x), Array.from(d.y)])""")
        want = geometry([amplitude * s for s in m["shape"]])
        assert len(got) == len(want)
        for (gx, gy), (wx, wy) in zip(got, want):
            assert gx == pytest.approx(wx, abs=1e-12) and gy == pytest.approx(wy, abs=1e-12)
    first = figs.nth(0)
    first.scroll_into_view_if_needed()
    start = page.evaluate("() => JSON.stringify(document.querySelectorAll('div.mode-shape')[0]._fullData[1].y)")
    first.locator(".updatemenu-button").first.click()
    page.wait_for_timeout(800)  # at most 250 ms a frame (the balloon's bounce: a 325 s period)
    moved = page.evaluate("() => JSON.stringify(document.querySelectorAll('div.mode-shape')[0]._fullData[1].y)")
    assert moved != start
    page.screenshot(path=str(OUTPUT / f"modes-shapes-{scenario}-playing.png"))
    page.close()
