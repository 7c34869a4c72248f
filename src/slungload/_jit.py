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
"""

from __future__ import annotations

from typing import Any

import numba


def njit_noalloc(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(cache=True, **kwargs)`` without reference counting (see module doc).

    Use as ``@njit_noalloc`` or ``@njit_noalloc(error_model="numpy")``."""
    kwargs.setdefault("cache", True)
    kwargs["_nrt"] = False
    return numba.njit(*args, **kwargs)
