"""Tests of the hand-written C FMI 2.0 Co-Simulation FMUs, compiled at test time."""

import ctypes
import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CoSimulation,
    fmi2Discard,
    fmi2Error,
    fmi2LastSuccessfulTime,
    fmi2OK,
    fmi2Terminated,
)
from fmpy.validation import validate_fmu

from cosim.build import cfmu
from cosim.build.cfmu import CFmuBuildError, build_all_c_fmus, build_c_fmu

NAMES = ["cdiscard", "cfault", "cgain", "cintegrator", "cminimal", "conce", "coscillator", "cterminate"]

MANDATORY_FUNCTIONS = {
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2SetReal",
    "fmi2GetInteger",
    "fmi2SetInteger",
    "fmi2GetBoolean",
    "fmi2SetBoolean",
    "fmi2GetString",
    "fmi2SetString",
    "fmi2DoStep",
}
"""FMI 2.0 CS functions every FMU must export (all that cminimal exports)."""

FMPY_FUNCTIONS = {name for name in dir(FMU2Slave) if name.startswith("fmi2")}
"""FMI functions fmpy's FMU2Slave resolves in its constructor."""

Messages = list[tuple[int, str, str]]
"""Logged (status, category, message) tuples."""


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Build all C FMUs once per test session."""
    return build_all_c_fmus(tmp_path_factory.mktemp("c_fmus"))


def _callbacks(messages: Messages) -> fmi2CallbackFunctions:
    """FMI callbacks that append every logged message to ``messages``."""

    def logger(
        env: object, instance: bytes, status: int, category: bytes, message: bytes
    ) -> None:
        messages.append((status, category.decode(), message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


OpenSlave = Callable[..., tuple[FMU2Slave, dict[str, int], Messages]]


@pytest.fixture
def open_slave(fmus: dict[str, Path], tmp_path: Path) -> Iterator[OpenSlave]:
    """Factory: instantiate + initialize an FMU2Slave (freed at teardown)."""
    opened: list[FMU2Slave] = []

    def open_(
        name: str, start: dict[str, float] | None = None
    ) -> tuple[FMU2Slave, dict[str, int], Messages]:
        md = read_model_description(fmus[name])
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        slave = FMU2Slave(
            guid=md.guid,
            modelIdentifier=md.coSimulation.modelIdentifier,
            unzipDirectory=extract(fmus[name], tmp_path / f"{name}{len(opened)}"),
            instanceName=name,
        )
        messages: Messages = []
        slave.instantiate(callbacks=_callbacks(messages), loggingOn=True)
        opened.append(slave)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        if start:
            slave.setReal([vrs[k] for k in start], list(start.values()))
        slave.exitInitializationMode()
        return slave, vrs, messages

    yield open_
    for slave in opened:
        slave.freeInstance()


def test_all_models_built(fmus: dict[str, Path]) -> None:
    assert sorted(fmus) == NAMES
    assert all(path.is_file() and path.suffix == ".fmu" for path in fmus.values())


@pytest.mark.parametrize("name", NAMES)
def test_validate(fmus: dict[str, Path], name: str) -> None:
    assert validate_fmu(str(fmus[name])) == []


def test_cgain_simulate(fmus: dict[str, Path]) -> None:
    result = simulate_fmu(
        fmus["cgain"],
        start_values={"u": 2.5, "k": -3.0},
        stop_time=1.0,
        output_interval=0.1,
    )
    assert len(result) == 11
    np.testing.assert_array_equal(result["y"], -7.5)


def test_cgain_direct_feedthrough(open_slave: OpenSlave) -> None:
    slave, vrs, _ = open_slave("cgain", {"k": 4.0})
    slave.setReal([vrs["u"]], [1.5])
    assert slave.getReal([vrs["y"]]) == [6.0]  # without a doStep


def test_cgain_state_unsupported(open_slave: OpenSlave) -> None:
    slave, _, messages = open_slave("cgain")
    with pytest.raises(FMICallException) as info:
        slave.getFMUstate()
    assert info.value.status == fmi2Error
    assert (
        messages[-1][0] == fmi2Error and "canGetAndSetFMUstate=false" in messages[-1][2]
    )


def test_wrong_guid_rejected(fmus: dict[str, Path], tmp_path: Path) -> None:
    slave = FMU2Slave(
        guid="{wrong}",
        modelIdentifier="cgain",
        unzipDirectory=extract(fmus["cgain"], tmp_path),
    )
    messages: Messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=_callbacks(messages))
    assert "GUID" in messages[-1][2]
    slave.freeLibrary()


def test_cintegrator_exact(fmus: dict[str, Path]) -> None:
    # binary fractions: x = x0 + u t must hold exactly
    result = simulate_fmu(
        fmus["cintegrator"],
        start_values={"u": 3.0, "x0": 0.5},
        stop_time=2.0,
        output_interval=0.125,
    )
    assert len(result) == 17
    np.testing.assert_array_equal(result["x"], 0.5 + 3.0 * result["time"])


def test_cintegrator_decimal_steps(fmus: dict[str, Path]) -> None:
    result = simulate_fmu(
        fmus["cintegrator"],
        start_values={"u": -2.0, "x0": 1.0},
        stop_time=1.0,
        output_interval=0.01,
    )
    np.testing.assert_allclose(
        result["x"], 1.0 - 2.0 * result["time"], rtol=0, atol=1e-13
    )


def test_coscillator_analytic(fmus: dict[str, Path]) -> None:
    m, k, c, x0, force = 2.0, 8.0, 0.8, 1.0, 1.0  # kg, N/m, N.s/m, m, N
    result = simulate_fmu(
        fmus["coscillator"],
        start_values={"m": m, "k": k, "c": c, "x0": x0, "F": force},
        stop_time=10.0,
        output_interval=0.01,
    )
    t = result["time"]
    x_eq = force / k
    omega_n = math.sqrt(k / m)
    sigma = c / (2.0 * m)
    omega_d = math.sqrt(omega_n**2 - sigma**2)
    decay = np.exp(-sigma * t)
    x = x_eq + (x0 - x_eq) * decay * (
        np.cos(omega_d * t) + sigma / omega_d * np.sin(omega_d * t)
    )
    v = -(x0 - x_eq) * omega_n**2 / omega_d * decay * np.sin(omega_d * t)
    assert len(t) == 1001
    np.testing.assert_allclose(result["x"], x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result["v"], v, rtol=0, atol=1e-6)


def _run(
    slave: FMU2Slave, vrs: list[int], t: float, h: float, n: int
) -> list[list[float]]:
    """Do n steps of size h from t and return the values of vrs after each step."""
    values = []
    for j in range(n):
        slave.doStep(currentCommunicationPoint=t + j * h, communicationStepSize=h)
        values.append(slave.getReal(vrs))
    return values


def test_coscillator_state_round_trip(open_slave: OpenSlave) -> None:
    slave, vrs, _ = open_slave("coscillator", {"F": 0.3, "c": 0.2, "x0": -0.5})
    out = [vrs["x"], vrs["v"]]
    _run(slave, out, 0.0, 0.01, 100)
    state = slave.getFMUstate()
    reference = _run(slave, out, 1.0, 0.01, 50)

    slave.setFMUstate(state)
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == 1.0
    assert _run(slave, out, 1.0, 0.01, 50) == reference  # bit-identical

    restored = slave.deSerializeFMUstate(slave.serializeFMUstate(state))
    slave.setFMUstate(restored)
    assert _run(slave, out, 1.0, 0.01, 50) == reference
    slave.freeFMUstate(restored)
    slave.freeFMUstate(state)


def test_cdiscard_large_step(open_slave: OpenSlave) -> None:
    slave, vrs, messages = open_slave("cdiscard", {"u": 1.0, "x0": 2.0})
    with pytest.raises(FMICallException) as info:
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    assert info.value.status == fmi2Discard
    assert messages[-1][:2] == (fmi2Discard, "logStatusDiscard")
    assert slave.getReal([vrs["x"]]) == [2.0]  # state untouched
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == 0.0
    assert slave.getBooleanStatus(fmi2Terminated) is False

    slave.doStep(
        currentCommunicationPoint=0.0, communicationStepSize=0.01
    )  # no exception: fmi2OK
    assert slave.getReal([vrs["x"]]) == [2.01]
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == 0.01


def test_cdiscard_max_step_parameter(open_slave: OpenSlave) -> None:
    slave, vrs, _ = open_slave("cdiscard", {"u": 1.0, "max_step": 0.2})
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.2)
    assert slave.getReal([vrs["x"]]) == [0.2]


def test_cdiscard_simulate_small_steps(fmus: dict[str, Path]) -> None:
    result = simulate_fmu(
        fmus["cdiscard"],
        start_values={"u": 1.0},
        stop_time=1.0,
        output_interval=0.01,
        timeout=10,
    )
    assert result["time"][-1] == pytest.approx(1.0)
    np.testing.assert_allclose(result["x"], result["time"], rtol=0, atol=1e-13)


def test_cterminate_requests_termination(open_slave: OpenSlave) -> None:
    slave, vrs, messages = open_slave("cterminate", {"u": 2.0, "x0": 1.0})
    for j in range(4):
        slave.doStep(currentCommunicationPoint=0.1 * j, communicationStepSize=0.1)
    assert slave.getBooleanStatus(fmi2Terminated) is False

    with pytest.raises(FMICallException) as info:
        slave.doStep(currentCommunicationPoint=0.4, communicationStepSize=0.1)
    assert info.value.status == fmi2Discard
    assert slave.getBooleanStatus(fmi2Terminated) is True
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == 0.5
    assert slave.getReal([vrs["x"]]) == [pytest.approx(2.0, abs=1e-14)]
    status, category, message = messages[-1]
    assert (status, category) == (
        fmi2Discard,
        "logStatusDiscard",
    ) and "stop_at" in message

    with pytest.raises(FMICallException) as info:
        slave.doStep(currentCommunicationPoint=0.5, communicationStepSize=0.1)
    assert info.value.status == fmi2Error
    slave.terminate()


def test_cterminate_simulate_stops(fmus: dict[str, Path]) -> None:
    result = simulate_fmu(
        fmus["cterminate"],
        start_values={"u": 2.0, "stop_at": 0.25},
        stop_time=1.0,
        output_interval=0.1,
        timeout=10,
    )
    assert result["time"][-1] == 0.25
    assert result["x"][-1] == pytest.approx(0.5, abs=1e-14)


def test_cminimal_exports_only_mandatory_functions(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    assert MANDATORY_FUNCTIONS < FMPY_FUNCTIONS and len(FMPY_FUNCTIONS) == 34
    minimal = ctypes.CDLL(
        str(Path(extract(fmus["cminimal"], tmp_path), "binaries/linux64/cminimal.so"))
    )
    assert {
        name for name in FMPY_FUNCTIONS if hasattr(minimal, name)
    } == MANDATORY_FUNCTIONS
    full = ctypes.CDLL(
        str(
            Path(
                extract(fmus["cgain"], tmp_path / "cgain"), "binaries/linux64/cgain.so"
            )
        )
    )
    assert all(hasattr(full, name) for name in FMPY_FUNCTIONS)


def test_cminimal_rejected_by_fmpy(fmus: dict[str, Path], tmp_path: Path) -> None:
    """fmpy 0.3.32 resolves all FMU2Slave functions eagerly: cminimal fails."""
    md = read_model_description(fmus["cminimal"])
    with pytest.raises(AttributeError, match="undefined symbol: fmi2"):
        FMU2Slave(
            guid=md.guid,
            modelIdentifier="cminimal",
            unzipDirectory=extract(fmus["cminimal"], tmp_path),
        )


def test_cminimal_runs_with_lazy_lookup(fmus: dict[str, Path], tmp_path: Path) -> None:
    """Drive cminimal through ctypes, resolving only the functions that are called."""
    md = read_model_description(fmus["cminimal"])
    lib = ctypes.CDLL(
        str(Path(extract(fmus["cminimal"], tmp_path), "binaries/linux64/cminimal.so"))
    )
    c_double, c_int, c_void_p = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
    vr_array, real_array, int_array = (
        ctypes.c_uint * 1,
        ctypes.c_double * 1,
        ctypes.c_int * 1,
    )
    lib.fmi2Instantiate.restype = c_void_p
    lib.fmi2Instantiate.argtypes = [
        ctypes.c_char_p,
        c_int,
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.POINTER(fmi2CallbackFunctions),
        c_int,
        c_int,
    ]
    lib.fmi2SetupExperiment.argtypes = [
        c_void_p,
        c_int,
        c_double,
        c_double,
        c_int,
        c_double,
    ]
    lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
    for name in (
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2FreeInstance",
    ):
        getattr(lib, name).argtypes = [c_void_p]
    for name in ("fmi2SetReal", "fmi2GetReal", "fmi2GetInteger"):
        getattr(lib, name).argtypes = [
            c_void_p,
            ctypes.c_void_p,
            ctypes.c_size_t,
            ctypes.c_void_p,
        ]

    messages: Messages = []
    callbacks = _callbacks(messages)
    inst = lib.fmi2Instantiate(
        b"minimal",
        fmi2CoSimulation,
        md.guid.encode(),
        b"",
        ctypes.byref(callbacks),
        0,
        0,
    )
    assert inst
    assert lib.fmi2SetupExperiment(inst, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
    assert lib.fmi2EnterInitializationMode(inst) == fmi2OK
    assert lib.fmi2SetReal(inst, vr_array(1), 1, real_array(3.0)) == fmi2OK  # k
    assert lib.fmi2ExitInitializationMode(inst) == fmi2OK
    for j in range(5):
        assert lib.fmi2SetReal(inst, vr_array(0), 1, real_array(j)) == fmi2OK  # u
        assert lib.fmi2DoStep(inst, 0.1 * j, 0.1, 1) == fmi2OK
    y, n = real_array(), int_array()
    assert lib.fmi2GetReal(inst, vr_array(2), 1, y) == fmi2OK
    assert lib.fmi2GetInteger(inst, vr_array(0), 1, n) == fmi2OK
    assert (y[0], n[0]) == (12.0, 5)
    assert lib.fmi2Terminate(inst) == fmi2OK
    lib.fmi2FreeInstance(inst)
    assert messages == []


def test_build_reports_compiler_errors(tmp_path: Path) -> None:
    source_dir = tmp_path / "src"
    source_dir.mkdir()
    (source_dir / "broken.c").write_text("int f(void) { return undefined_symbol; }\n")
    (source_dir / "broken.xml").write_text(
        (cfmu.DEFAULT_SOURCE_DIR / "cgain.xml")
        .read_text()
        .replace('modelIdentifier="cgain"', 'modelIdentifier="broken"')
    )
    with pytest.raises(
        CFmuBuildError, match="(?s)compiling .*broken.c failed.*undefined_symbol"
    ):
        build_c_fmu("broken", tmp_path / "out", source_dir)


def test_build_reports_missing_gcc(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(cfmu.shutil, "which", lambda name: None)
    with pytest.raises(CFmuBuildError, match="gcc was not found"):
        build_c_fmu("cgain", tmp_path)
