"""Potts tractor-semitrailer: scenario ``tractor-semitrailer`` (this folder), units ``models/tractor_semitrailer/``,
parameters from one file (``cosim_units/data/tractor-semitrailer.json``, read by the units and by
:mod:`.reference`), monolithic linear and nonlinear references (:mod:`.reference`), modes, Bode and loads/ride
reports (:mod:`.report`). Registers ``modes`` (monolithic and hinge-consistent co-simulated), ``bode`` and
``report`` with :mod:`cosim.describe.registry`."""

from __future__ import annotations

from pathlib import Path

from ...describe.registry import register

SCENARIO = "tractor-semitrailer"


def _labelled(eigenvalues, shapes, names, with_shapes: bool = False) -> list[dict]:
    """Mode dicts labelled by their largest coordinate; ``with_shapes``: each also carries its complex shape
    over ``names`` (largest component 1) as ``shape`` (real parts) and ``shape_imag`` (imaginary parts),
    drawn by :func:`geometry` in the modes report."""
    import numpy as np

    from ...analysis.modes import modes_from_eigenvalues, sort_modes

    labels = [f"mostly {names[int(np.argmax(np.abs(shapes[:len(names), j])))]}" for j in range(len(eigenvalues))]
    if not with_shapes:
        return modes_from_eigenvalues(eigenvalues, labels)
    out = []
    for j, beta in enumerate(eigenvalues):  # one at a time, to keep each mode's shape beside it
        m = modes_from_eigenvalues([beta], [labels[j]], zero_tol=1e-9 * max(abs(b) for b in eigenvalues))
        for d in m:
            q = np.asarray(shapes[:len(names), j], complex)
            d.update(shape=[float(v) for v in q.real], shape_imag=[float(v) for v in q.imag])
        out += m
    return sort_modes(out)


def _step(step: float | None, system) -> float:
    """The macro step of the co-simulated runs (s): the user's, else the scenario's (as loaded)."""
    if step is not None:
        return float(step)
    from ...describe.scenario import load

    return float((system if system is not None else load(SCENARIO)).experiment.step)


def linear_modes(parameters: dict | None = None, system=None, **_: object) -> list[dict]:
    """Damped modes of the monolithic linear model (II-13) with the scenario settings applied."""
    from ...analysis import modal
    from . import reference as ref
    from .report import params_from_settings

    p, _speed = params_from_settings(parameters, system)
    M, C, K, names = ref.matrices(p)
    dam = modal.damped_modes(M, C, K)
    return _labelled(dam.eigenvalues, dam.shapes, names, with_shapes=True)


def cosim_modes(parameters: dict | None = None, step: float | None = None, runtime: str = "auto",
                method=None, duration: float = 0.5, amplitude: float = 1e-4, system=None, **_: object) -> list[dict]:
    """Co-simulated modes from the 12 kingpin-consistent free responses of :func:`.report.cosim_modes`
    (every setting, the step, method and runtime applied to every run; ``duration`` (s) of each response,
    ``amplitude`` (m, rad; m/s, rad/s) of each perturbation)."""
    from . import reference as ref
    from .report import COSIM_POSITIONS, _identify, params_from_settings

    p, _speed = params_from_settings(parameters, system)
    m = _identify(p, _step(step, system), duration, amplitude, method, parameters, runtime, system=system)
    return _labelled(m.eigenvalues, m.shapes, [*COSIM_POSITIONS][: len(ref.COORDINATES)])


def geometry(shape, parameters: dict | None = None, system=None, **_: object) -> list[tuple[list, list]]:
    """The side view (x forward, z up, m: tractor body, trailer body, kingpin, axles, tyres, road) displaced
    by ``shape`` = (X1, X3, X4, X5, theta1, theta2) (m, rad) with every setting applied (.side_view)."""
    from .report import params_from_settings
    from .side_view import displaced

    return displaced(params_from_settings(parameters, system)[0], shape)


geometry.axes = ("x [m] (forward)", "z [m]")
geometry.amplitude = 0.15  # m or rad at a drawn shape's largest coordinate (display only)
geometry.scaling = "m or rad at the largest coordinate"


def modes_detail(parameters: dict | None = None, step: float | None = None, runtime: str = "auto",
                 system=None, **_: object) -> str:
    from .report import modes_report, params_from_settings

    return modes_report(params_from_settings(parameters, system)[0], cosim=True, step=_step(step, system),
                        parameters=parameters, runtime=runtime, system=system)


def bode_arguments(parser) -> None:
    parser.add_argument("--speed", type=float, nargs="+", default=[10.0, 20.0, 30.0], help="vehicle speeds [m/s]")
    parser.add_argument("--checks", type=int, default=0, help="steady-state co-simulation checks per speed")


def bode(parameters: dict | None = None, step: float | None = None, plot_dir: Path | None = None,
         speed=(10.0, 20.0, 30.0), checks: int = 0, runtime: str = "auto", system=None, **_: object) -> str:
    from .report import bode_report, params_from_settings

    plot = Path(plot_dir) / "bode.png" if plot_dir is not None else None
    return bode_report(speed, params_from_settings(parameters, system)[0], checks=checks, plot=plot,
                       step=_step(step, system), parameters=parameters, runtime=runtime, system=system)


def report_arguments(parser) -> None:
    parser.add_argument("--settle", type=float, default=1.0, help="statistics from this time on [s]")
    parser.add_argument("--cab-x", type=float, default=0.0, help="cab point ahead of the tractor CG [m]")
    parser.add_argument("--cab-z", type=float, default=0.0, help="cab point above the tractor CG [m]")


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir: Path | None = None, settle: float = 1.0, cab_x: float = 0.0, cab_z: float = 0.0,
           **_: object) -> str:
    from .report import loads_report

    return loads_report(dict(parameters or {}), stop_time=10.0 if stop_time is None else stop_time, step=step,
                        plot_dir=plot_dir, cab=(cab_x, cab_z), settle=settle)


_LAST_LOADS: list = [None, None]  # (result, LoadsRide) of the last run evaluated: five metrics, one evaluation


def _loads(df, parameters: dict | None):
    from .report import loads_from_result

    if _LAST_LOADS[0] is not df:
        _LAST_LOADS[:] = [df, loads_from_result(df, dict(parameters or {}))]
    return _LAST_LOADS[1]


def _prepare() -> None:
    """What the first evaluation of a metric imports (0.4 s, scipy): once before a sweep's workers fork."""
    from .report import loads_from_result  # noqa: F401 - (``from . import report`` is the function below)


_LAST_DLC: list = [None, None]  # (result, DLC per axle) of the last run evaluated: three metrics, one evaluation


def _dlc(df, parameters: dict | None):
    """The DLC per axle of ``df``: the ride's evaluation (:func:`_loads`) where it was made, else the DLC alone."""
    if _LAST_LOADS[0] is df:
        return _LAST_LOADS[1].dlc
    if _LAST_DLC[0] is not df:
        from .report import dlc_from_result

        _LAST_DLC[:] = [df, dlc_from_result(df, dict(parameters or {}))]
    return _LAST_DLC[1]


def _dlc_metric(index: int, axle: str):
    def metric(df, parameters: dict | None = None, **_: object) -> float:
        return float(_dlc(df, parameters)[index])

    metric.__doc__ = (f"dynamic load coefficient of the {axle} axle: std(tyre force) / static tyre load over "
                      "t >= 1 s (as `cosim report`)")
    metric.outputs = ["front_tire.force", "rear_tire.force", "trailer_tire.force"]
    metric.prepare = _prepare
    return metric


def _ride_metric(direction: str, weighting: str):
    def metric(df, parameters: dict | None = None, **_: object) -> float:
        return float(_loads(df, parameters).weighted_rms[direction])

    metric.__doc__ = (f"ISO 2631-1 {weighting}-weighted RMS {direction} acceleration at the tractor CG (m/s2) "
                      "over t >= 1 s (as `cosim report`)")
    metric.outputs = ["tractor.vz", "tractor.vx", "tractor.pitch_rate"]
    metric.prepare = _prepare
    return metric


#: ``cosim sweep tractor-semitrailer --metric NAME``: pavement loads and ride per run.
METRICS = {"dlc.front": _dlc_metric(0, "front"), "dlc.rear": _dlc_metric(1, "rear"),
           "dlc.trailer": _dlc_metric(2, "trailer"), "iso2631.vertical": _ride_metric("vertical", "Wk"),
           "iso2631.fore-aft": _ride_metric("fore-aft", "Wd")}

register(SCENARIO, metrics=METRICS)

#: the tyre and suspension elements (cosim_units.suspension.NonlinearSpringDamper) of the scenario
ELEMENTS = ("front_tire", "rear_tire", "trailer_tire", "front_suspension", "rear_suspension", "trailer_suspension")


def _beyond_table(values: dict, parameters: dict | None = None, **_: object) -> list:
    """Modelling limit checked with every result: a spring or damper table (``spring = "table"``,
    ``damper = "table"``) holds its end force beyond its last row, so an element whose compression or rate
    leaves its table computes a force the table does not give. One check per element: the fraction of the
    communication points at which it was beyond its table (0 when it has no table)."""
    import numpy as np

    from ...run.invariants import Check

    checks = []
    for name in ELEMENTS:
        flag = values[f"{name}.beyond_table"]
        fraction = np.count_nonzero(flag > 0.5) / len(flag) if len(flag) else 0.0  # np.mean's value, exactly
        checks.append(Check("beyond_table", name, fraction, 0.0, "",
                            f"fraction of {len(flag)} communication points with the compression or its rate "
                            "beyond the spring or damper table, where its end force is held; extend the table "
                            "to cover the stroke"))
    return checks


_beyond_table.outputs = [f"{name}.beyond_table" for name in ELEMENTS]

#: the tyres (front, rear, trailer axle sets) and their force outputs (N, compression positive, from the static
#: equilibrium: the dynamic tyre force)
TIRES = ("front_tire", "rear_tire", "trailer_tire")


def _tire_tension(values: dict, parameters: dict | None = None, **_: object) -> list:
    """Modelling limit checked with every result: a linear tyre (``liftoff = 0``, the default) pulls its wheel
    to the road when the static load plus the dynamic tyre force would be negative, where a real wheel lifts off
    (the report's assumption 8; ``NAME.liftoff = 1`` models it). One check per tyre: the fraction of the
    communication points with the tyre in tension (0 for a tyre set to lift off)."""
    import numpy as np

    from ...run.invariants import Check
    from .report import static_tyre_loads_of

    parameters = dict(parameters or {})
    static = static_tyre_loads_of(parameters)
    checks = []
    for name, load in zip(TIRES, static):
        force = values[f"{name}.force"]
        lifts = float(parameters.get(f"{name}.liftoff", 0.0)) > 0.5
        fraction = 0.0 if lifts or not len(force) else float(np.count_nonzero(force < -load) / len(force))
        checks.append(Check("tire_tension", name, fraction, 0.0, "",
                            f"fraction of {len(force)} communication points with the tyre in tension (static load "
                            f"{load:.6g} N + {name}.force < 0 N); a real wheel lifts off there ({name}.liftoff = 1 "
                            "models that)"))
    return checks


_tire_tension.outputs = [f"{name}.force" for name in TIRES]

register(SCENARIO, limits={"beyond_table": _beyond_table, "tire_tension": _tire_tension})
register(SCENARIO, modes=linear_modes, cosim_modes=cosim_modes, modes_detail=modes_detail, bode=bode,
         bode_arguments=bode_arguments, report=report, report_arguments=report_arguments, geometry=geometry)
