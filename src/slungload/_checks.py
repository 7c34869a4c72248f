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
    source directory, not from a package index): with ``-e`` if this install is
    editable, so that adding an extra keeps it so (a regular install in its place moves
    the sources, and the compile cache, keyed by them, starts again)."""
    flag = "-e " if editable_install() else ""
    return (
        f'pip install {flag}".[{extra}]" in the slungload source directory (this'
        " environment's pip)"
    )


def editable_install() -> bool:
    """Whether slungload is installed in editable mode (``pip install -e``)."""
    import json
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        text = distribution("slungload").read_text("direct_url.json")
    except PackageNotFoundError:
        return False
    if not text:
        return False
    try:
        return bool(json.loads(text).get("dir_info", {}).get("editable", False))
    except (ValueError, AttributeError):
        return False
