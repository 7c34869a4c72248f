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
one private option the package relies on (with the dispatcher subclass below), and
every function it applies to is covered by the tests.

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
is inlined everywhere would depend on which caller happened to compile it first. The
same holds for the error model, which it sets to ``"numpy"`` unless asked otherwise
(a division by zero gives inf or NaN, which the kernel's divergence check reports,
instead of raising). It was inherited before: ``os4.blade_element_coefficients`` had
the kernel's ``"numpy"`` while the hover factors, compiled first from a plain ``njit``
function at packing time, used another signature; when they came to share its
signature it took Python's error model (zero checks and their exception paths), and
LLVM stopped inlining it into the OS4 derivative and the log row (the warm OS4 mission
about 5-10 % slower until this default).

No entry point from Python, unless asked (``python=True``). numba gives every compiled
function a CPython wrapper (unboxing its arguments from Python objects) and a C
wrapper, and optimises and emits both with the function, though a function called only
from other compiled functions never runs either; for a tuple-of-arrays signature the
CPython wrapper is as large as a small function. Without them a three-line function
compiles in half the time (0.12 → 0.06 s), and the cold first run of the OS4 mission
takes 2-21 % (median 7 %) less CPU time, in seven alternating pairs. numba would let
Python call such a function and jump to its missing entry point (a crash), so the
decorator makes it a ``CoreDispatcher`` (a subclass of numba's ``CPUDispatcher`` that
only overrides the call from Python): the call raises a ``TypeError`` naming the ways
out, the function's ``py_func`` (its plain Python version) or ``python=True``. The
functions that the package's Python code or the tests call are marked
``python=True``, which a test checks by scanning the sources.
"""

from __future__ import annotations

from typing import Any

import numba
from numba.core.registry import CPUDispatcher


class CoreDispatcher(CPUDispatcher):
    """A numba dispatcher compiled without a Python entry point (module doc): other
    compiled functions call it; Python gets a clear error instead of a crash."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        f = self.py_func
        raise TypeError(
            f"{f.__module__}.{f.__qualname__} is compiled for the compiled core only "
            "(no Python entry point, see slungload._jit): call its .py_func for the "
            "Python version, or decorate it with njit_noalloc(python=True)"
        )


def njit_noalloc(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(cache=True, **kwargs)`` without reference counting (see module doc).

    Use as ``@njit_noalloc`` or ``@njit_noalloc(nogil=True)``; add
    ``forceinline=True`` for a function on the hot path with few call sites, and
    ``python=True`` for one that Python code calls (module doc). The error model is
    numpy's unless given (module doc)."""
    python = kwargs.pop("python", False)
    kwargs.setdefault("cache", True)
    kwargs.setdefault("forceinline", False)
    kwargs.setdefault("error_model", "numpy")
    kwargs["_nrt"] = False
    kwargs["no_cfunc_wrapper"] = True
    kwargs["no_cpython_wrapper"] = not python
    if args and callable(args[0]):
        return _finish(numba.njit(**kwargs)(args[0]), python)
    jit = numba.njit(*args, **kwargs)
    return lambda f: _finish(jit(f), python)


def _finish(disp: Any, python: bool) -> Any:
    # (numba.config.DISABLE_JIT gives back the plain function: nothing to do)
    if not python and type(disp) is CPUDispatcher:
        disp.__class__ = CoreDispatcher
    return disp
