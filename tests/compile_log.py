"""Counting jax's traces and XLA compiles of one function, through ``jax.monitoring`` events."""

from __future__ import annotations

import jax

# XLA's default backend optimisation level, for a jit whose run outweighs its compile (the suite
# compiles at level 0, conftest.py); passed as ``jax.jit(f, compiler_options=OPTIMISED)``.
OPTIMISED = {"xla_backend_optimization_level": 2}

TRACE_EVENT = "/jax/core/compile/jaxpr_trace_duration"
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"


class CompileLog:
    """``with CompileLog("train_step") as log: ...`` then ``log.traces`` / ``log.compiles``: how many
    times a function whose name contains the given one was traced / compiled inside the block."""

    def __init__(self, name: str):
        self.name = name
        self.traces = 0
        self.compiles = 0

    def _listen(self, event: str, duration: float, **kw) -> None:
        if self.name not in str(kw.get("fun_name", "")):
            return
        self.traces += event == TRACE_EVENT
        self.compiles += event == COMPILE_EVENT

    def __enter__(self) -> CompileLog:
        jax.monitoring.register_event_duration_secs_listener(self._listen)
        return self

    def __exit__(self, *exc) -> None:
        jax.monitoring.unregister_event_duration_listener(self._listen)
