"""The unit form: one declarative Python source from which both FMUs of a unit are built.

A unit is a class deriving from :class:`FormUnit` with three methods:

* ``declare(self, d)``: parameters, choices, strings, inputs (``rate=True`` adds the slope input
  ``<name>_rate``), states, outputs, ports, tables and the integrator, each with its unit of measure.
  Runs at build time and at instantiation: loops over class attributes (ports, attachments) are fine.
* ``derivatives(self, v, m) -> {state: d(state)/dt}`` (units with states);
* ``outputs(self, v, m) -> {output: value}`` for the outputs that are not states.

``v`` holds the current values by name (``v.k``, ``v["P.fx"]`` or ``v.P_fx``; ``v.time`` in s; tables
by name), ``m`` is the math namespace (:mod:`cosim_units.mathns`). Inside ``derivatives`` a rate input
already has its value at the stage time, ``u + u_rate * s``. The functions are plain float arithmetic:
no Python branch on a value (use ``m.where``), no numpy, no data-dependent loop. They run as they are
in the Python runtime (pythonfmu) and are traced into C for the native runtime (:mod:`.trace`).

Integrators (the framework's, the same arithmetic in both runtimes): :class:`NoStates`, :class:`Exact`
(affine units: matrix exponential of the linear ODE with inputs linear in time), :class:`RK4`
(classical, fixed or parameter-given sub-steps), :class:`Select` (one of them by a choice parameter).

Order of calls (FMI 2.0 CS): instantiate -> setup experiment -> enter initialization mode -> set
parameters/inputs (outputs read here show the initial states from the parameters) -> exit
initialization mode (parameter checks, tables built, integrator set up) -> [set inputs -> do_step ->
get outputs]* -> terminate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from operator import itemgetter
from typing import Any

from pythonfmu.enums import Fmi2Status

from . import primitives, shared
from .base import Unit
from .dimensions import DERIVED, dimension, format_dimension
from .mathns import m as MATH
from .pycode import propagation

# FMI 2.0 value references of a unit-form FMU (both runtimes), numbered from 1 as the standard allows: the spec's
# Real k has REAL_VR0 + k, String j has STRING_VR0 + j (FMI 2.0 value references are unique per type). 0 stays
# unused because OMSimulator reads FMI 3.0 ``dependencies`` as one-based indices and refuses 0; the FMI 3.0 build
# (cosim.build.native.description3) numbers from 1 too. Written by :mod:`.description`, read by the callbacks here.
REAL_VR0 = 1
STRING_VR0 = 1

# ----------------------------------------------------------------------------- declarations


@dataclass
class Var:
    """One FMI variable of a unit. ``kind``: parameter, input, output, choice, string."""

    name: str
    kind: str
    unit: str = "1"
    description: str = ""
    start: float | str = 0.0
    tunable: bool = False
    positive: bool = False
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] = ()
    rate_of: str | None = None
    state: str | None = None  # output showing this state

    @property
    def ident(self) -> str:
        return self.name.replace(".", "_")


@dataclass
class State:
    name: str
    unit: str
    description: str
    start: float | str  # a parameter name or a number
    init_mode: float | None = None  # value shown in initialization mode (None: the start value)


@dataclass
class TableDecl:
    name: str
    builder: str
    args: tuple[str, ...]  # parameter or string names, in the builder's argument order


class NoStates:
    """No states: do_step only advances the unit's time."""

    kind = "none"


class Exact:
    """Exact propagation of an affine unit y' = A y + b0 + b1 s (inputs linear in the step):
    y(h) = Phi y + Psi1 b0 + Psi2 b1 from one matrix exponential (degree-18 Taylor, scaling and squaring)."""

    kind = "exact"


@dataclass
class RK4:
    """Classical RK4 in n equal sub-steps: ``substeps`` a number or a parameter name (truncated to an
    integer, at least 1), or ``max_substep`` a parameter name (s): n = ceil(h / max_substep)."""

    substeps: int | str = 1
    max_substep: str | None = None
    kind = "rk4"


@dataclass
class Select:
    """One integrator per choice of the choice parameter ``by``."""

    by: str
    options: dict[str, Any]
    kind = "select"


@dataclass
class Spec:
    """Everything declared by a unit class (the model description and the integrator)."""

    name: str
    description: str
    reals: list[Var] = field(default_factory=list)  # value reference = index
    strings: list[Var] = field(default_factory=list)  # choices and free strings; value reference = index
    states: list[State] = field(default_factory=list)
    ports: list[dict[str, str]] = field(default_factory=list)
    tables: list[TableDecl] = field(default_factory=list)
    integrator: Any = field(default_factory=NoStates)
    default_step: float = 1e-3
    default_stop: float = 1.0

    def index(self) -> dict[str, Var]:
        return {v.name: v for v in self.reals + self.strings}

    def of(self, kind: str) -> list[Var]:
        return [v for v in self.reals + self.strings if v.kind == kind]


class Declaration:
    """The ``d`` argument of ``declare``: collects variables in declaration order."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.integrator: Any = NoStates()
        self._names: set[str] = set()

    def _add(self, var: Var) -> None:
        if var.name in self._names:
            raise ValueError(f"{self.spec.name}: variable {var.name!r} declared twice")
        if var.unit:
            try:
                dimension(var.unit)
            except ValueError as exc:
                raise ValueError(f"{self.spec.name}.{var.name}: {exc}") from None
        self._names.add(var.name)
        (self.spec.strings if var.kind in ("choice", "string") else self.spec.reals).append(var)

    def parameter(self, name: str, start: float, unit: str, description: str, tunable: bool = False,
                  positive: bool = False, min: float | None = None, max: float | None = None) -> None:
        """A real parameter; ``positive``/``min``/``max`` are checked when initialization ends."""
        self._add(Var(name, "parameter", unit, description, float(start), tunable, positive, min, max))

    def choice(self, name: str, start: str, choices: tuple[str, ...], description: str) -> None:
        """A string parameter restricted to ``choices`` (compare it with a string in the functions)."""
        if start not in choices:
            raise ValueError(f"{self.spec.name}.{name}: start {start!r} is not one of {choices}")
        self._add(Var(name, "choice", "", description, start, choices=tuple(choices)))

    def string(self, name: str, start: str, description: str) -> None:
        """A free string parameter (a file path...), usable only as a table builder argument."""
        self._add(Var(name, "string", "", description, start))

    def input(self, name: str, start: float, unit: str, description: str, rate: bool = False) -> None:
        """A continuous input; ``rate=True`` adds ``<name>_rate`` (unit/s), its slope within the step."""
        self._add(Var(name, "input", unit, description, float(start)))
        if rate:
            self._add(Var(f"{name}_rate", "input", f"{unit}/s" if unit != "1" else "1/s",
                          f"slope of {name} within the step", 0.0, rate_of=name))

    def output(self, name: str, unit: str, description: str) -> None:
        """An output computed by ``outputs``."""
        self._add(Var(name, "output", unit, description, 0.0))

    def state(self, name: str, unit: str, description: str, start: float | str = 0.0,
              output: bool = True, init_mode: float | None = None) -> None:
        """A state; its initial value is a parameter (by name) or a number. ``output`` exposes it.

        In initialization mode (an equilibrium solve) the state shows its start value, or ``init_mode``
        if given (e.g. 0 for coordinates measured from the static equilibrium)."""
        if isinstance(start, str) and start not in self._names:
            raise ValueError(f"{self.spec.name}: state {name!r} starts at undeclared parameter {start!r}")
        self.spec.states.append(State(name, unit, description, start, init_mode))
        if output:
            self._add(Var(name, "output", unit, description, 0.0, state=name))

    def port(self, name: str, kind: str, **variables: str) -> None:
        """A mechanical port: 'body' (x, v, a out; f in) or 'element' (x, v in; f out)."""
        self.spec.ports.append({"name": name, "kind": kind, **variables})

    def table(self, name: str, builder: str, *args: str) -> None:
        """A table built at initialization by ``builder`` (primitives.BUILDERS) from named parameters."""
        if builder not in primitives.BUILDERS:
            raise ValueError(f"{self.spec.name}: unknown table builder {builder!r}")
        self.spec.tables.append(TableDecl(name, builder, tuple(args)))

    def default_experiment(self, stop_time: float, step: float) -> None:
        self.spec.default_stop, self.spec.default_step = float(stop_time), float(step)


# ----------------------------------------------------------------------------- values namespace


class Values:
    """Values by name for the unit functions: ``v.name``, ``v["dotted.name"]``, ``v.dotted_name``."""

    def __getitem__(self, name: str) -> Any:
        return self.__dict__[name]

    def __getattr__(self, name: str) -> Any:
        raise AttributeError(f"no variable, state or table named {name!r}")


def _names_of(spec: Spec) -> tuple[list[str], list[int], list[int], list[int]]:
    return ([v.name for v in spec.reals], [i for i, v in enumerate(spec.reals) if v.kind == "parameter"],
            [i for i, v in enumerate(spec.reals) if v.kind == "input"],
            [i for i, v in enumerate(spec.reals) if v.kind == "output"])


# ----------------------------------------------------------------------------- linear algebra (both runtimes)


def _matmul(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    n, k, p = len(a), len(b), len(b[0]) if b else 0
    out = []
    for i in range(n):
        row = []
        ai = a[i]
        for j in range(p):
            acc = 0.0
            for q in range(k):
                acc += ai[q] * b[q][j]
            row.append(acc)
        out.append(row)
    return out


def expm(a: list[list[float]]) -> list[list[float]]:
    """Matrix exponential: scaling and squaring with a degree-18 Taylor polynomial (C twin: cs_expm)."""
    n = len(a)
    norm = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            col += abs(a[i][j])
        if col > norm:
            norm = col
    s = int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    scale = 2.0 ** s
    b = [[a[i][j] / scale for j in range(n)] for i in range(n)]
    term = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    out = [row[:] for row in term]
    for k in range(1, 19):
        term = _matmul(term, b)
        for i in range(n):
            for j in range(n):
                term[i][j] = term[i][j] / k
                out[i][j] = out[i][j] + term[i][j]
    for _ in range(s):
        out = _matmul(out, out)
    return out


def propagators(a: list[list[float]], h: float) -> tuple[list, list, list]:
    """Phi = e^{Ah}, Psi1 = int_0^h e^{A(h-s)} ds, Psi2 = int_0^h e^{A(h-s)} s ds, from the exponential
    of [[A, I, 0], [0, 0, I], [0, 0, 0]] h (C twin: cs_propagators)."""
    n = len(a)
    big = [[0.0] * (3 * n) for _ in range(3 * n)]
    for i in range(n):
        for j in range(n):
            big[i][j] = a[i][j] * h
        big[i][n + i] = h
        big[n + i][2 * n + i] = h
    e = expm(big)
    phi = [e[i][:n] for i in range(n)]
    psi1 = [e[i][n:2 * n] for i in range(n)]
    psi2 = [e[i][2 * n:] for i in range(n)]
    return phi, psi1, psi2


def rk4_substeps(integ: RK4, params: dict[str, float], h: float) -> int:
    if integ.max_substep is not None:
        return max(1, int(math.ceil(h / params[integ.max_substep] - 1e-9)))
    n = integ.substeps if not isinstance(integ.substeps, str) else params[integ.substeps]
    return max(1, int(n))


# ----------------------------------------------------------------------------- the Python runtime


def _getter(idx: list[int]) -> Any:
    """A function of a list giving the tuple of its items at positions ``idx`` (C-level for two or more)."""
    if len(idx) > 1:
        return itemgetter(*idx)
    if idx:
        return lambda x, i=idx[0]: (x[i],)
    return lambda x: ()


@dataclass
class Groups:
    """The output groups of a unit class as the Python runtime's callbacks use them (the grouping of both
    runtimes: :func:`.pycode.output_groups`; one group of every output for a unit that cannot be traced).
    Bit masks of groups: ``out_group`` per real the group computing it (0: not an output; a state's output is
    copied from the states with group 1), ``reads`` per real the groups reading it, ``step`` the groups a step
    changes, ``all`` every group. ``gets`` remembers per tuple of value references read their getter and the
    groups computing them, ``sets`` their positions (checked: in initialization mode, after it)."""

    all: int
    out_group: list[int]
    reads: list[int]
    step: int
    gets: dict[tuple[int, ...], tuple[Any, int]] = field(default_factory=dict)
    sets: tuple[dict[tuple[int, ...], list[int]], dict[tuple[int, ...], list[int]]] = field(
        default_factory=lambda: ({}, {}))

    @classmethod
    def of(cls, spec: Spec, fast: Any) -> Groups:
        if fast is None:
            return cls(1, [1 if v.kind == "output" else 0 for v in spec.reals], [1] * len(spec.reals), 1)
        out_group = [0] * len(spec.reals)
        for g, vrs in enumerate(fast.groups):
            for vr in vrs:
                out_group[vr] = 1 << g
        for i, v in enumerate(spec.reals):
            if v.state:
                out_group[i] = 1
        return cls((1 << len(fast.groups)) - 1, out_group, list(fast.reads), fast.step)



class FormUnit(Unit):
    """pythonfmu slave running a unit written in the unit form (the Python runtime)."""

    _spec_cache: dict[type, Spec] = {}
    _compiled_cache: dict[type, Any] = {}
    _groups_cache: dict[type, Groups] = {}

    # -------- declaration, shared with the native build
    @classmethod
    def spec(cls) -> Spec:
        got = FormUnit._spec_cache.get(cls)
        if got is None:
            doc = (cls.__doc__ or cls.__name__).strip().splitlines()[0]
            got = Spec(cls.__name__, doc)
            d = Declaration(got)
            cls.declare(object.__new__(cls), d)
            got.integrator = d.integrator
            _check_integrator(got)
            FormUnit._spec_cache[cls] = got
        return got

    @classmethod
    def blank(cls) -> FormUnit:
        """An instance for calling the unit functions outside pythonfmu (build time, tracing)."""
        return object.__new__(cls)

    def declare(self, d: Declaration) -> None:
        raise NotImplementedError

    def derivatives(self, v: Values, m: Any) -> dict[str, Any]:
        return {}

    def outputs(self, v: Values, m: Any) -> dict[str, Any]:
        return {}

    # the callbacks the pythonfmu wrapper looks up by name at every call, with a new name string each time (so past
    # the type's attribute cache): each unit class holds them in its own namespace, found at the first class searched
    _PER_CALL = ("get_real", "set_real", "do_step", "_get_fmu_state", "_set_fmu_state")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in FormUnit._PER_CALL:
            setattr(cls, name, next(k.__dict__[name] for k in cls.__mro__ if name in k.__dict__))

    # -------- instance
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        spec = type(self).spec()
        self._spec = spec
        self._r = [v.start if v.kind != "output" else 0.0 for v in spec.reals]
        self._str = [str(v.start) for v in spec.strings]
        self._real_at = {REAL_VR0 + k: k for k in range(len(spec.reals))}  # value reference -> position
        self._string_at = {STRING_VR0 + k: k for k in range(len(spec.strings))}
        self._x = [0.0] * len(spec.states)
        self._initialized = False
        self._tables: dict[str, primitives.Table] = {}
        self._a: list[list[float]] | None = None
        self._prop_cache: dict[float, Any] = {}  # step size -> compiled exact step (pycode.propagation)
        names, self._p_idx, self._u_idx, self._y_idx = _names_of(spec)
        self._rate_pairs = [(names.index(v.rate_of), i) for i, v in enumerate(spec.reals) if v.rate_of]
        self._state_out = {v.state: i for i, v in enumerate(spec.reals) if v.state}
        out = self._state_out
        self._state_pairs = [(k, out[s.name]) for k, s in enumerate(spec.states) if s.name in out]  # state, output
        # value reference -> position of the Reals a set may change: before the end of initialization, after it
        self._settable = ({REAL_VR0 + k: k for k, v in enumerate(spec.reals) if v.kind != "output"},
                          {REAL_VR0 + k: k for k, v in enumerate(spec.reals)
                           if v.kind == "input" or (v.kind == "parameter" and v.tunable)})
        self._func_out = [i for i in self._y_idx if spec.reals[i].state is None]
        self._fast = type(self)._compiled()
        groups = FormUnit._groups_cache.get(type(self))
        if groups is None:
            groups = FormUnit._groups_cache[type(self)] = Groups.of(spec, self._fast)
        self._groups, self._gets = groups, groups.gets
        self._sets = groups.sets[0]  # the checked positions of value references set now (in initialization mode)
        self._stale = groups.all  # bit mask of the output groups not computed for the current values
        self._reads = [groups.all] * len(spec.reals)  # per real the groups a change invalidates (now: every group)
        self._variant: tuple[Any, Any] | None = None  # the compiled equations of this run (after initialization)
        self._C: list[float] = []  # choice indices and tables as the compiled equations take them
        self._T: list[primitives.Table | None] = []
        self._integ: Any = None  # the integrator of the choices (set when initialization ends)

    def to_xml(self, model_options: dict[str, str] | None = None):
        from .description import model_description

        return model_description(type(self), runtime="python")

    # -------- values
    def _params(self) -> dict[str, Any]:
        spec = self._spec
        out = {spec.reals[i].name: self._r[i] for i in self._p_idx}
        for var, value in zip(spec.strings, self._str):
            out[var.name] = value
        return out

    def _initial_states(self, init_mode: bool = False) -> list[float]:
        p = self._params()
        return [s.init_mode if init_mode and s.init_mode is not None else
                float(p[s.start]) if isinstance(s.start, str) else float(s.start) for s in self._spec.states]

    def _values(self, x: list[float], rs: list[float], t: float) -> Values:
        """The ``v`` namespace for the unit's own functions (used when the unit cannot be traced)."""
        spec = self._spec
        vals = Values()
        d = vals.__dict__
        for i in self._p_idx:
            d[spec.reals[i].name] = rs[i]
        for i in self._u_idx:
            d[spec.reals[i].name] = rs[i]
        for var, value in zip(spec.strings, self._str):
            d[var.name] = value
        for st, value in zip(spec.states, x):
            d[st.name] = value
        for name, table in self._tables.items():
            d[name] = table
        for k in [k for k in d if "." in k]:
            d[k.replace(".", "_")] = d[k]
        d["time"] = t
        return vals

    def _stage_reals(self, r: list[float], s: float) -> list[float]:
        """Reals ``r`` with the inputs at stage time s within the step: u + u_rate * s (C twin: cs_stage)."""
        rs = list(r)
        for i, k in self._rate_pairs:
            rs[i] = r[i] + r[k] * s
        return rs

    def _derivs(self, x: list[float], t: float, s: float, r: list[float] | None = None) -> list[float]:
        """d(state)/dt at states ``x`` and time ``t`` (s), the inputs at stage time ``s`` (s) within the step
        (u + u_rate * s, computed inside the compiled equations; C twin: cs_stage then cs_derivs), of the reals
        ``r`` (default: the instance's)."""
        r = self._r if r is None else r
        if self._fast is not None:
            return (self._variant or self._select_variant())[1](r, x, t, self._C, self._T, s)
        got = self.derivatives(self._values(x, self._stage_reals(r, s), t), MATH)
        return [float(got[st.name]) for st in self._spec.states]

    def _choice_index(self) -> list[float]:
        return [float(v.choices.index(value)) if v.kind == "choice" and value in v.choices else 0.0
                for v, value in zip(self._spec.strings, self._str)]

    def _table_list(self) -> list[primitives.Table | None]:
        return [self._tables.get(t.name) for t in self._spec.tables]

    def _select_variant(self) -> tuple[Any, Any]:
        """The compiled ``(_outputs, _derivs)`` specialised on the current choices and fixed parameters
        (:class:`.pycode.Specialised`), with the choice indices and tables they take. Kept from the end of
        initialization (nothing it depends on can change then) until an FMU state is restored; before, chosen
        again at every call (parameters, choices and tables may change between calls)."""
        self._C, self._T = self._choice_index(), self._table_list()
        fast = self._fast
        got = fast.variant(fast.key(self._r, self._C))
        if self._initialized:
            self._variant = got
        return got

    @classmethod
    def _compiled(cls) -> Any:
        """The unit's traced equations as straight-line Python (:mod:`.pycode`, one variant per key),
        once per class; None when the unit cannot be traced (its functions then run as written)."""
        cache = FormUnit._compiled_cache
        if cls not in cache:
            # a bundled unit (content-hashed module and package): traced once per process (cosim_units.shared)
            key = (cls.__module__, cls.__qualname__)
            store = shared.cache("compiled") if shared.package_is_hashed() and shared.HASHED.search(key[0]) else {}
            if key not in store:
                try:
                    from .description import trace_unit
                    from .pycode import compile_unit

                    shared.remember(store, key, compile_unit(trace_unit(cls)), 256)
                except Exception:  # noqa: BLE001 - any tracing problem: run the functions as written
                    shared.remember(store, key, None, 256)
            cache[cls] = store[key]
        return cache[cls]

    def _update_outputs(self, need: int) -> None:
        """Compute the output groups of bit mask ``need`` that are out of date (in initialization mode every
        group, after the parameter checks and the tables, from the initial states; C twin: cs_update_outputs)."""
        todo = (need if self._initialized else self._groups.all) & self._stale
        if not todo:
            return
        if not self._initialized:  # parameters may be anything yet: report a bad one, not its consequence
            _check_parameters(self._spec, self._params())
            if self._spec.tables:  # outputs read in initialization mode (an equilibrium solve) need them
                self._build_tables()
        x = self._x if self._initialized else self._initial_states(init_mode=True)
        r = self._r
        if todo & 1:
            for k, i in self._state_pairs:
                r[i] = x[k]
        if self._func_out:
            if self._fast is not None:
                (self._variant or self._select_variant())[0](r, x, self.time, self._C, self._T, todo)
            else:
                got = self.outputs(self._values(x, r, self.time), MATH)
                for i in self._func_out:
                    r[i] = float(got[self._spec.reals[i].name])
        self._stale &= ~todo

    # -------- FMI callbacks (exception-safe through the base class pattern)
    def _real_index(self, vr: int) -> int:
        """Position in the spec's reals of Real value reference ``vr`` (numbered from REAL_VR0)."""
        try:
            return self._real_at[vr]
        except KeyError:
            raise ValueError(f"no Real with value reference {vr}") from None

    def _string_index(self, vr: int) -> int:
        """Position in the spec's strings of String value reference ``vr`` (numbered from STRING_VR0)."""
        try:
            return self._string_at[vr]
        except KeyError:
            raise ValueError(f"no String with value reference {vr}") from None

    def get_real(self, vrs: list[int]) -> list[float]:
        try:
            got = self._gets.get(tuple(vrs))
            if got is None:
                got = self._new_get(vrs)
            pick, need = got
            if self._stale & need or not self._initialized:
                self._update_outputs(need)
            return list(pick(self._r))
        except Exception as exc:  # noqa: BLE001 - never escape into the host
            self._fail("get_real", exc)
            return [math.nan] * len(vrs)

    def _new_get(self, vrs: list[int]) -> tuple[Any, int]:
        """(C-level getter of the positions of ``vrs``, the groups computing them), checked and remembered
        for the class at their first read."""
        idx = [self._real_index(vr) for vr in vrs]  # raises, naming an unknown value reference
        need = 0
        for k in idx:
            need |= self._groups.out_group[k]
        got = self._groups.gets[tuple(vrs)] = (_getter(idx), need)
        return got

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            idx = self._sets.get(tuple(vrs))
            if idx is None:
                idx = self._new_set(vrs)
            r, reads = self._r, self._reads
            for k, value in zip(idx, values):
                if value != r[k] or not value:  # new bits (+0.0 == -0.0: a zero always counts as new)
                    r[k] = float(value)
                    self._stale |= reads[k]
        except Exception as exc:  # noqa: BLE001
            self._fail("set_real", exc)

    def _new_set(self, vrs: list[int]) -> list[int]:
        """The positions of ``vrs``, checked (settable now) and remembered for the class at their first set."""
        settable = self._settable[1 if self._initialized else 0]
        idx = []
        for vr in vrs:
            k = settable.get(vr)
            if k is None:
                self._refuse_set(vr)
            idx.append(k)
        self._sets[tuple(vrs)] = idx
        return idx

    def _refuse_set(self, vr: int) -> None:
        """Raise the reason why Real ``vr`` cannot be set now (unknown, an output, a fixed parameter)."""
        var = self._spec.reals[self._real_index(vr)]  # raises, naming an unknown value reference
        if var.kind == "output":
            raise ValueError(f"{var.name} is an output and cannot be set")
        raise ValueError(f"{var.name} is a fixed parameter and cannot be set after initialization")

    def get_string(self, vrs: list[int]) -> list[str]:
        try:
            return [self._str[self._string_index(vr)] for vr in vrs]
        except Exception as exc:  # noqa: BLE001
            self._fail("get_string", exc)
            return [""] * len(vrs)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        try:
            for vr, value in zip(vrs, values):
                k = self._string_index(vr)
                var = self._spec.strings[k]
                if self._initialized:
                    raise ValueError(f"{var.name} is a fixed parameter and cannot be set after initialization")
                if var.kind == "choice" and value not in var.choices:
                    raise ValueError(f"{var.name}={value!r} is not one of {', '.join(var.choices)}")
                self._str[k] = str(value)
            self._stale = self._groups.all
        except Exception as exc:  # noqa: BLE001
            self._fail("set_string", exc)

    def _no_such(self, what: str, vrs: list[int]) -> None:
        raise TypeError(f"{self._spec.name} has no {what} variables (value references {list(vrs)})")

    def get_integer(self, vrs: list[int]) -> list[int]:
        try:
            self._no_such("Integer", vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("get_integer", exc)
        return [0] * len(vrs)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        try:
            self._no_such("Integer", vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("set_integer", exc)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        try:
            self._no_such("Boolean", vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("get_boolean", exc)
        return [False] * len(vrs)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        try:
            self._no_such("Boolean", vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("set_boolean", exc)

    def exit_initialization_mode(self) -> bool:
        try:
            _check_parameters(self._spec, self._params())
            self._build_tables()
            self._variant = None
            self._x = self._initial_states()
            self._integ = _integrator(self._spec, self._params())  # by a choice: fixed from here on
            self._substeps = (math.nan, 1)  # (step size, RK4 sub-steps) of the last step
            if self._integ.kind == "exact":
                self._a = self._linear_matrix()
                self._prop_cache = {}
            self._initialized = True
            self._stale = self._groups.all
            self._reads, self._sets = self._groups.reads, self._groups.sets[1]
            return True
        except Exception as exc:  # noqa: BLE001 - must never escape into the host
            self._fail("exit_initialization_mode", exc)
            return False

    def _build_tables(self) -> None:
        """Build the tables from the current parameters, unless they are already built from the same
        values (initialization mode rebuilds them when a parameter changes; C twin: cs_build_tables)."""
        p = self._params()
        key = tuple(tuple(p[a] for a in t.args) for t in self._spec.tables)
        if self.__dict__.get("_table_key") == key:
            return
        tables = {t.name: primitives.BUILDERS[t.builder](*[p[a] for a in t.args], resources=self.resources or "")
                  for t in self._spec.tables}
        self._tables, self._table_key = tables, key

    def _linear_matrix(self) -> list[list[float]]:
        """A of the affine ODE: column j = f(e_j, 0) - f(0, 0) (C twin: the same probes; the inputs are zero, so
        staging them at s = 0 gives them unchanged: 0 + 0 * 0)."""
        n = len(self._spec.states)
        rz = list(self._r)
        for i in self._u_idx:
            rz[i] = 0.0
        f0 = self._derivs([0.0] * n, 0.0, 0.0, rz)
        cols = []
        for j in range(n):
            e = [0.0] * n
            e[j] = 1.0
            fj = self._derivs(e, 0.0, 0.0, rz)
            cols.append([fj[i] - f0[i] for i in range(n)])
        return [[cols[j][i] for j in range(n)] for i in range(n)]

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self.fault:
                self.log(f"unit is in error since {self.fault}", Fmi2Status.error)
                return False
            if not self._initialized:
                raise RuntimeError("do_step before initialization ended")
            self._step(current_time, step_size)
            self.time = current_time + step_size
            self._stale |= self._groups.step
            if not all(map(math.isfinite, self._x)):
                for s, value in zip(self._spec.states, self._x):
                    if not math.isfinite(value):
                        raise FloatingPointError(f"state {s.name} became {value} at t={self.time:.9g} s")
            return True
        except Exception as exc:  # noqa: BLE001
            self._fail(f"do_step(t={current_time:.9g} s, h={step_size:.3g} s)", exc)
            return False

    def _step(self, t: float, h: float) -> None:
        integ = self._integ
        if integ.kind == "none":
            return
        if integ.kind == "exact":
            self._x = self._exact(t, h)
        else:
            if self._substeps[0] != h:  # the sub-step parameters are fixed: the count changes only with h
                self._substeps = (h, rk4_substeps(integ, self._params(), h))
            self._x = self._rk4(t, h, self._substeps[1])

    def _exact(self, t: float, h: float) -> list[float]:
        got = self._prop_cache.get(h)
        if got is None:  # the last 8 step sizes (like the native runtime's cache)
            if len(self._prop_cache) >= 8:
                del self._prop_cache[next(iter(self._prop_cache))]
            got = self._prop_cache[h] = _exact_step(self._a, h)
        zero = [0.0] * len(self._x)
        b0 = self._derivs(zero, t, 0.0)
        f1 = self._derivs(zero, t, 1.0)
        return got(self._x, b0, f1)  # Phi y + Psi1 b0 + Psi2 (f1 - b0), summed as the C twin (cs_exact)

    def _rk4(self, t: float, h: float, n: int) -> list[float]:
        dt = h / n
        y = list(self._x)
        ns = len(y)
        f = self._derivs
        for i in range(n):
            s = i * dt
            k1 = f(y, t + s, s)
            y2 = [y[j] + 0.5 * dt * k1[j] for j in range(ns)]
            mid = s + 0.5 * dt
            k2 = f(y2, t + mid, mid)
            y3 = [y[j] + 0.5 * dt * k2[j] for j in range(ns)]
            k3 = f(y3, t + mid, mid)
            y4 = [y[j] + dt * k3[j] for j in range(ns)]
            k4 = f(y4, t + (s + dt), s + dt)
            y = [y[j] + dt * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) / 6.0 for j in range(ns)]
        return y

    # -------- FMU state: a plain copy of the few mutable fields
    def _get_fmu_state(self) -> dict[str, Any]:
        try:  # tables and the matrix A are never changed in place: shared, not copied
            return {"_r": self._r[:], "_str": self._str[:], "_x": self._x[:], "_initialized": self._initialized,
                    "time": self.time, "fault": self.fault, "_tables": self._tables, "_a": self._a}
        except Exception as exc:  # noqa: BLE001
            self._fail("get_fmu_state", exc)
            return {}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            # a state this instance saved after initialization: its tables and matrix A are this instance's own
            # objects (built when initialization ended, never rebuilt after), its fixed parameters the same
            same = (self._initialized and state["_initialized"] and state["_tables"] is self._tables
                    and state["_a"] is self._a and state["_str"] == self._str)
            self._r, self._str, self._x = list(state["_r"]), list(state["_str"]), list(state["_x"])
            self._initialized, self.time, self.fault = state["_initialized"], state["time"], state["fault"]
            self._tables, self._a = state["_tables"], state["_a"]
            self._stale = self._groups.all
            self._reads = self._groups.reads if self._initialized else [self._groups.all] * len(self._r)
            self._sets = self._groups.sets[1 if self._initialized else 0]
            if not same:  # from another instance, or from before the end of initialization: the compiled variant,
                # the integrator, the RK4 sub-steps and the exact propagators are chosen again
                self._variant = None
                self._substeps = (math.nan, 1)  # (step size, RK4 sub-steps)
                self._prop_cache = {}
                if self._initialized:
                    self._integ = _integrator(self._spec, self._params())
        except Exception as exc:  # noqa: BLE001
            self._fail("set_fmu_state", exc)



# ----------------------------------------------------------------------------- shared by the instances of a process

def _exact_step(a: list[list[float]], h: float) -> Any:
    """The compiled exact step (:func:`.pycode.propagation`) of matrix ``a`` and step ``h`` (s), computed once per
    process for the same bits of both (the last 256 kept; cosim_units.shared)."""
    store = shared.cache("exact")
    key = (len(a), tuple(x.hex() for row in a for x in row), h.hex())
    got = store.get(key)
    if got is None:
        got = shared.remember(store, key, propagation(*propagators(a, h)), 256)
    return got


# ----------------------------------------------------------------------------- checks (both runtimes)


def _integrator(spec: Spec, params: dict[str, Any]) -> Any:
    integ = spec.integrator
    if integ.kind == "select":
        return integ.options[params[integ.by]]
    return integ


def _check_integrator(spec: Spec) -> None:
    integ = spec.integrator
    options = integ.options.values() if integ.kind == "select" else [integ]
    if integ.kind == "select":
        var = spec.index().get(integ.by)
        if var is None or var.kind != "choice" or set(integ.options) != set(var.choices):
            raise ValueError(f"{spec.name}: Select({integ.by!r}) needs one integrator per choice of that choice")
    for o in options:
        if o.kind in ("exact", "rk4") and not spec.states:
            raise ValueError(f"{spec.name}: integrator {o.kind} without states")
        if o.kind == "rk4":
            for ref in (o.substeps, o.max_substep):
                if isinstance(ref, str) and spec.index().get(ref, Var("", "")).kind != "parameter":
                    raise ValueError(f"{spec.name}: RK4 refers to {ref!r}, not a real parameter")
    if spec.states and integ.kind == "none":
        raise ValueError(f"{spec.name}: states declared but no integrator (d.integrator = Exact() or RK4(...))")


def parameter_problem(var: Var, value: float) -> str | None:
    """The message for a parameter value outside its declared range, or None."""
    unit = "" if var.unit in ("1", "") else f" {var.unit}"
    if not math.isfinite(value):
        return f"{var.name} must be finite, got {value}"
    if var.positive and not value > 0.0:
        return f"{var.name} must be > 0{unit}, got {value!r}"
    if var.min is not None and value < var.min:
        return f"{var.name} must be >= {var.min!r}{unit}, got {value!r}"
    if var.max is not None and value > var.max:
        return f"{var.name} must be <= {var.max!r}{unit}, got {value!r}"
    return None


def _check_parameters(spec: Spec, params: dict[str, Any]) -> None:
    for var in spec.reals:
        if var.kind == "parameter":
            problem = parameter_problem(var, params[var.name])
            if problem:
                raise ValueError(problem)
    for var in spec.strings:
        if var.kind == "choice" and params[var.name] not in var.choices:
            raise ValueError(f"{var.name}={params[var.name]!r} is not one of {', '.join(var.choices)}")


__all__ = ["DERIVED", "Exact", "FormUnit", "NoStates", "RK4", "Select", "Spec", "Values", "format_dimension"]
