"""The decorator of the compiled core's allocation-free functions.

numba's runtime (NRT) keeps a reference count on every array; each array or view a
compiled function hands to another that is not inlined costs an atomic increment and
decrement. On the fast path, whose functions take their scratch from one workspace and
allocate nothing, those atomics were more than half of the time of a flight (measured
with gdb samples of the OS4 mission: 55 % in ``NRT_incref``/``NRT_decref``), and, being
atomics on arrays shared by the threads of a batch, they also kept two threads from
scaling. A function compiled without the runtime keeps no counts; numba then refuses,
at compile time, anything that would allocate, so the decorator also enforces what the
``*_into``/``*_ws``/``*_t`` names promise. The callers (who own the arrays) keep them
alive for the call.

One rule comes with it: such a function must not return an array (or a tuple holding
one) to Python or to a reference-counting caller, which would release a reference it
was never given. Scalars and tuples of scalars are what they return; a tuple of arrays
(``kernel.run_context``) is built only for other functions of this kind.

``_nrt`` is numba's own switch for this (its test-suite compiles with it); it is the
one private option the package relies on, and every function it applies to is covered
by the tests.

Inlining on the hot path (``forceinline=True``, numba's option that gives the function
LLVM's ``alwaysinline``). numba passes each array argument of a call that is not
inlined as 5 + 2·ndim machine words on the stack, so a ``*_ws`` function taking the
run's context and workspace (two tuples of about twenty arrays) costs about 190 stores
a call; at five derivatives, an RK4 step, the guards, the log row and the period
itself, that was a third of a control period (measured: the OS4 mission 130-145 ms →
83-92 ms with the kernel's hot functions, the model's wrench and the controller's laws
inlined, results bit-identical). LLVM inlines at each call site of the function's
callers; numba still compiles the function once (its own IR inlining,
``inline="always"``, retypes the body at every call site and made the cold compile
half as long again). So a function marked so should have few call sites, and rare call
sites go through an outlined wrapper (``kernel.rk4_outlined``).

The decorator sets ``forceinline=False`` explicitly: numba lets a function compiled
from within a ``forceinline`` function inherit the flag, so otherwise whether a callee
is inlined everywhere would depend on which caller happened to compile it first.
"""

from __future__ import annotations

from typing import Any

import numba


def njit_noalloc(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(cache=True, **kwargs)`` without reference counting (see module doc).

    Use as ``@njit_noalloc`` or ``@njit_noalloc(error_model="numpy")``; add
    ``forceinline=True`` for a function on the hot path with few call sites (module doc)."""
    kwargs.setdefault("cache", True)
    kwargs.setdefault("forceinline", False)
    kwargs["_nrt"] = False
    return numba.njit(*args, **kwargs)
