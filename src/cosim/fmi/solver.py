"""CVODE (SUNDIALS 7, the build bundled with fmpy) for the Model Exchange units of :mod:`cosim.fmi.me`.

Variable-order, variable-step BDF with a dense direct linear solver (Jacobian by CVODE's difference
quotients), local error control ``|e_i| <= rtol * |x_i| + atol_i`` (weighted RMS norm), and root finding on
event indicators (CVODE's Illinois-type secant search, roots located to ~100 machine epsilons of t).
One step at a time (``CV_ONE_STEP``) up to a stop time that is never passed, so the caller can call
``fmi2CompletedIntegratorStep`` after every accepted step.

Why CVODE: maintained (LLNL, SUNDIALS 7.x), the solver fmpy and OMSimulator use for Model Exchange, BDF for
stiff models and error control on every state; fmpy ships its binaries for Linux, Windows and macOS, so
cosim gains no dependency. The right-hand side and the root functions are Python callbacks (ctypes).
"""

from __future__ import annotations

from collections.abc import Callable
from ctypes import POINTER, byref, c_double, c_int, c_long, c_void_p

import numpy as np
from fmpy.sundials import (
    CV_BDF,
    CV_ROOT_RETURN,
    CV_SUCCESS,
    NV_DATA_S,
    SUN_COMM_NULL,
    CVodeSetLinearSolver,
    N_VDestroy_Serial,
    N_VNew_Serial,
    SUNContext,
    SUNContext_Create,
    SUNContext_PushErrHandler,
    SUNDenseMatrix,
    SUNErrHandlerFn,
    SUNLinSol_Dense,
)
from fmpy.sundials import cvode as _cv
from fmpy.sundials.libraries import sundials_core, sundials_cvode

CV_ONE_STEP = 2
CV_TSTOP_RETURN = 1


def _bind(lib, name: str, argtypes: list, restype=c_int):
    fn = getattr(lib, name)
    fn.argtypes, fn.restype = argtypes, restype
    return fn


_SetStopTime = _bind(sundials_cvode, "CVodeSetStopTime", [c_void_p, c_double])
_GetNumSteps = _bind(sundials_cvode, "CVodeGetNumSteps", [c_void_p, POINTER(c_long)])
_GetNumRhsEvals = _bind(sundials_cvode, "CVodeGetNumRhsEvals", [c_void_p, POINTER(c_long)])
_LinSolFree = _bind(sundials_core, "SUNLinSolFree", [c_void_p])
_MatDestroy = _bind(sundials_core, "SUNMatDestroy", [c_void_p], None)
_ContextFree = _bind(sundials_core, "SUNContext_Free", [POINTER(c_void_p)])

VERSION = "SUNDIALS 7 (fmpy's build)"

Rhs = Callable[[float, np.ndarray, np.ndarray], int]  # (t, x, dx out) -> 0 ok, <0 failed
Roots = Callable[[float, np.ndarray, np.ndarray], int]  # (t, x, z out) -> 0 ok, <0 failed


class CvodeError(RuntimeError):
    """CVODE failed (a return flag < 0); the message names the flag and CVODE's own words."""


class Cvode:
    """One CVODE integrator for ``n`` states and ``nz`` root functions (``rhs``, ``roots`` as above).

    ``rtol`` relative, ``atol`` absolute tolerance per state (same units as the states). :meth:`reinit`
    restarts at a time and state (after an event or an input change), :meth:`step` takes one step towards
    ``t_stop`` (never past it); a later :meth:`step` continues from there with the solver's history."""

    def __init__(self, n: int, nz: int, rhs: Rhs, roots: Roots, rtol: float, atol: np.ndarray) -> None:
        self.n, self.nz = n, nz
        self._rhs, self._roots = rhs, roots
        self.error: str = ""
        self.callback_error: BaseException | None = None
        self._ctx = SUNContext()
        self._check(SUNContext_Create(SUN_COMM_NULL, byref(self._ctx)), "SUNContext_Create")
        self._errfn = SUNErrHandlerFn(self._on_error)  # kept: C holds the pointer
        SUNContext_PushErrHandler(self._ctx, self._errfn, None)
        self._y = N_VNew_Serial(n, self._ctx)
        self._atol = N_VNew_Serial(n, self._ctx)
        self.y = np.ctypeslib.as_array(NV_DATA_S(self._y), (n,))
        np.ctypeslib.as_array(NV_DATA_S(self._atol), (n,))[:] = atol
        self._mem = _cv.CVodeCreate(CV_BDF, self._ctx)
        self._f = _cv.CVRhsFn(self._f_c)
        self._g = _cv.CVRootFn(self._g_c)
        self._check(_cv.CVodeInit(self._mem, self._f, 0.0, self._y), "CVodeInit")
        self._check(_cv.CVodeSVtolerances(self._mem, rtol, self._atol), "CVodeSVtolerances")
        if nz:
            self._check(_cv.CVodeRootInit(self._mem, nz, self._g), "CVodeRootInit")
            _cv.CVodeSetNoInactiveRootWarn(self._mem)
        self._A = SUNDenseMatrix(n, n, self._ctx)
        self._LS = SUNLinSol_Dense(self._y, self._A, self._ctx)
        self._check(CVodeSetLinearSolver(self._mem, self._LS, self._A), "CVodeSetLinearSolver")
        self._check(_cv.CVodeSetMaxNumSteps(self._mem, 100_000), "CVodeSetMaxNumSteps")
        self._tret = c_double(0.0)
        self._roots_found = (c_int * max(nz, 1))()
        self._count = c_long(0)
        self._base = [0, 0]  # steps and rhs evaluations before the last reinit

    # -------------------------------------------------------------- callbacks (never raise into C)
    def _on_error(self, line, func, file, msg, code, user_data, ctx) -> None:
        try:
            self.error = f"{(func or b'').decode()}: {(msg or b'').decode()}"
        except Exception:  # noqa: BLE001 - a callback from C must never raise
            pass

    def _f_c(self, t: float, y, ydot, user_data) -> int:
        try:
            x = np.ctypeslib.as_array(NV_DATA_S(y), (self.n,))
            dx = np.ctypeslib.as_array(NV_DATA_S(ydot), (self.n,))
            return self._rhs(t, x, dx)
        except BaseException as exc:  # noqa: BLE001 - a callback from C must never raise
            self.callback_error = exc
            return -1

    def _g_c(self, t: float, y, gout, user_data) -> int:
        try:
            x = np.ctypeslib.as_array(NV_DATA_S(y), (self.n,))
            z = np.ctypeslib.as_array(gout, (self.nz,))
            return self._roots(t, x, z)
        except BaseException as exc:  # noqa: BLE001 - a callback from C must never raise
            self.callback_error = exc
            return -1

    # -------------------------------------------------------------- integration
    def _check(self, flag: int, call: str) -> None:
        if flag < 0:
            raise CvodeError(f"{call} returned {flag}" + (f" ({self.error})" if self.error else ""))

    def reinit(self, t: float, x: np.ndarray) -> None:
        """Restart at time ``t`` (s) from state ``x`` (order 1, new initial step)."""
        self.y[:] = x
        self.error = ""
        steps, rhs = self.steps, self.rhs_evals
        self._base = [steps, rhs]
        self._check(_cv.CVodeReInit(self._mem, t, self._y), "CVodeReInit")

    def step(self, t_stop: float) -> tuple[float, bool, bool]:
        """One internal step towards ``t_stop``: (time reached, a root was found, ``t_stop`` reached).
        ``y`` holds the state at the time reached. An exception raised in a callback is raised here."""
        self._check(_SetStopTime(self._mem, t_stop), "CVodeSetStopTime")
        flag = _cv.CVode(self._mem, t_stop, self._y, byref(self._tret), CV_ONE_STEP)
        if self.callback_error is not None:  # the FMU's error, raised by a callback (e.g. FmuError)
            exc, self.callback_error = self.callback_error, None
            raise exc
        if flag < 0:
            self._check(flag, "CVode")
        return self._tret.value, flag == CV_ROOT_RETURN, flag == CV_TSTOP_RETURN

    def roots(self) -> np.ndarray:
        """Which root functions crossed zero at the last root return (+1 rising, -1 falling, 0 none)."""
        self._check(_cv.CVodeGetRootInfo(self._mem, self._roots_found), "CVodeGetRootInfo")
        return np.array(self._roots_found[:self.nz])

    @property
    def steps(self) -> int:
        """Internal steps taken over the integrator's life."""
        _GetNumSteps(self._mem, byref(self._count))
        return self._base[0] + self._count.value

    @property
    def rhs_evals(self) -> int:
        """Right-hand-side evaluations over the integrator's life (difference-quotient Jacobians included)."""
        _GetNumRhsEvals(self._mem, byref(self._count))
        return self._base[1] + self._count.value

    def free(self) -> None:
        if self._mem:
            _cv.CVodeFree(byref(c_void_p(self._mem)))
            _LinSolFree(self._LS)
            _MatDestroy(self._A)
            N_VDestroy_Serial(self._y)
            N_VDestroy_Serial(self._atol)
            _ContextFree(byref(self._ctx))
            self._mem = None


__all__ = ["Cvode", "CvodeError", "CV_SUCCESS", "VERSION"]
