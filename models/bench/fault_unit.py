"""Fault-injection unit for the master's failure handling (tests): an integrator that fails on purpose.

x' = u (exact for a held input), y = gain * u (direct feedthrough). From the first step that ends after
``fault_time`` (s) on, depending on ``mode``: "raise" raises RuntimeError inside ``step`` (the base class
catches it, logs it through the FMU logger and returns fmi2Error, so the host never sees a Python
exception), "nan" makes x NaN, "none" does nothing. Faults that take the host process down, for process
isolation (docs/isolation.md): "abort" (os.abort), "segfault" (reads address 0 through ctypes), "hang"
(loops forever), "memory" (keeps 16 MiB blocks without bound).

Python runtime only: the unit raises exceptions on purpose and branches on the mode in Python, which is
what it tests, so it stays a hand-written :class:`cosim_units.base.Unit` and is not in the unit form.
``native = False`` tells ``cosim build --native`` to skip it (with a note naming the unit); scenarios
using it run with the Python runtime.
"""

import ctypes
import os

from cosim_units.base import Unit


class FaultInjector(Unit):
    """Integrator with an injected fault at ``fault_time``; SI units."""

    native = False  # Python runtime only: no native FMU is built (see the module docstring)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("fault_time", 1.0, "s", "time after which the fault is injected")
        self.parameter("gain", 1.0, "1", "feedthrough gain of y")
        self.parameter("x0", 0.0, "1", "initial value of x")
        self.string_parameter("mode", "raise", "kind of fault",
                              ("raise", "nan", "none", "abort", "segfault", "hang", "memory"))
        self.input("u", 0.0, "1", "input")
        self.x = 0.0
        self.output("x", "1", "integral of u", getter=lambda: self.x, initial=["x0"])
        self.output("y", "1", "gain * u", getter=lambda: self.gain * self.u, depends=["u"], initial=["gain", "u"])

    def initialize(self):
        self.x = self.x0

    def step(self, t, h):
        if t + h > self.fault_time * (1.0 + 1e-12) + 1e-15:
            if self.mode == "raise":
                raise RuntimeError(f"injected fault: fault_time {self.fault_time} s passed (step to {t + h:.6g} s)")
            if self.mode == "nan":
                self.x = float("nan")
                return
            if self.mode == "abort":
                os.abort()
            if self.mode == "segfault":
                ctypes.string_at(0)
            while self.mode == "hang":
                pass
            hoard = []
            while self.mode == "memory":
                hoard.append(b"\1" * (16 << 20))
        self.x += self.u * h
