"""The two type rules the package's argument checks share: a whole number and a real
number, neither of them a ``bool`` (``True`` is an ``int`` to Python, never a count or a
gain to a user) nor a string."""

from __future__ import annotations

from typing import Any

import numpy as np


def is_int(value: Any) -> bool:
    """``value`` is a Python or numpy integer (not a bool)."""
    return not isinstance(value, bool) and isinstance(value, int | np.integer)


def is_real(value: Any) -> bool:
    """``value`` is a Python or numpy integer or float (not a bool); it may be NaN or inf,
    which the range checks that follow refuse."""
    return not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)


def install_hint(extra: str) -> str:
    """How to install the optional extra ``extra`` (slungload is installed from its
    source directory, not from a package index)."""
    return f'pip install ".[{extra}]" in the slungload source directory (this environment\'s pip)'
