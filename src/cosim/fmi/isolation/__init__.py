"""Process isolation of units: :class:`IsolatedUnit` runs a :class:`cosim.fmi.unit.Unit` in a worker process
(docs/isolation.md). A crash, a hang past the call deadline or runaway memory in the unit becomes a
:class:`cosim.errors.WorkerFailure` in the master, which keeps running."""

from .proxy import DEFAULT_CALL_TIMEOUT, DEFAULT_MEMORY_LIMIT, IsolatedBlock, IsolatedUnit

__all__ = ["DEFAULT_CALL_TIMEOUT", "DEFAULT_MEMORY_LIMIT", "IsolatedBlock", "IsolatedUnit"]
