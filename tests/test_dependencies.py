"""The package's declared dependencies are the ones its code imports: every core
dependency of pyproject.toml is imported somewhere in ``src/slungload`` (none is dead
weight in a light install), and every third-party import there is a core dependency or
one of the extras (an undeclared import would fail on a fresh machine)."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "slungload"


def _name(req: str) -> str:
    return re.split(r"[\s<>=!~\[;]", req, maxsplit=1)[0].lower().replace("_", "-")


def _names(req: str) -> set[str]:
    """The distribution of a requirement and those its extras name where they are
    distributions of their own (``dask[distributed]``: dask and distributed)."""
    extra = re.search(r"\[([^\]]*)\]", req)
    return {_name(req)} | ({_name(e) for e in extra.group(1).split(",")} if extra else set())


def _imports() -> set[str]:
    """Top-level modules imported by the package's code (absolute imports only)."""
    mods: set[str] = set()
    for f in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                mods |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods.add(node.module.split(".")[0])
    return mods - {"slungload"} - set(sys.stdlib_module_names)


def _distributions(mods: set[str]) -> set[str]:
    dists = packages_distributions()
    out = set()
    for m in mods:
        assert m in dists, f"{m} is imported by slungload but installed by no distribution"
        out |= {_name(d) for d in dists[m]}
    return out


def test_core_dependencies_are_imported_and_imports_are_declared():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    core = {_name(r) for r in project["dependencies"]}
    extras = set().union(
        *(
            _names(r)
            for k, reqs in project["optional-dependencies"].items()
            if k not in ("test", "all")
            for r in reqs
        )
    )
    used = _distributions(_imports())
    assert core - used == set(), f"declared but imported by nothing: {sorted(core - used)}"
    assert used - core - extras == set(), (
        f"imported but not declared: {sorted(used - core - extras)}"
    )
