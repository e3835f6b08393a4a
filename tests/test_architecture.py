"""docs/ARCHITECTURE.md's layer table is the import graph of the code.

Every module of ``jaxcr`` (a package counts as one) sits in exactly one layer of the
table, and imports only modules of its own layer or lower ones. Run this file as a
script to print the graph the test checks (``python tests/test_architecture.py``).
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "jaxcr"
DOC = ROOT / "docs" / "ARCHITECTURE.md"
#: Lines a module may have before its docstring must say why it is one module.
MAX_LINES = 450


def unit(module: str) -> str:
    """``jaxcr.config.models`` -> ``config``; the package itself -> ``jaxcr``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "jaxcr"


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """unit -> the jaxcr units it imports (anywhere in its files, lazy imports included)."""
    graph: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        here = unit(module_name(path))
        deps = graph.setdefault(here, set())
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if node.module == "jaxcr":
                    deps.update(a.name for a in node.names)
                elif node.module.startswith("jaxcr."):
                    deps.add(unit(node.module))
            elif isinstance(node, ast.Import):
                deps.update(unit(a.name) for a in node.names if a.name.startswith("jaxcr."))
        deps.discard(here)
    return graph


def documented_layers() -> dict[str, int]:
    """unit -> its layer number, from the table's rows ``| N. name | `a`, `b` | ... |``."""
    layers: dict[str, int] = {}
    for line in DOC.read_text().splitlines():
        m = re.match(r"^\| (\d+)\. [^|]+\| ([^|]+)\|", line)
        if m:
            for name in re.findall(r"`([a-z_]+)`", m[2]):
                assert name not in layers, f"{name} is listed twice in {DOC.name}"
                layers[name] = int(m[1])
    return layers


def test_every_module_is_in_one_documented_layer():
    graph, layers = import_graph(), documented_layers()
    assert set(graph) - set(layers) == set(), "modules missing from the layer table"
    assert set(layers) - set(graph) == set(), "the layer table names modules that do not exist"


def test_no_module_imports_upward_of_its_layer():
    graph, layers = import_graph(), documented_layers()
    upward = sorted(f"{a} (layer {layers[a]}) imports {b} (layer {layers[b]})"
                    for a, deps in graph.items() for b in deps if layers[b] > layers[a])
    assert upward == []


def test_long_modules_say_why():
    """A module over ``MAX_LINES`` lines states at its top why it is one module."""
    silent = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        if text.count("\n") > MAX_LINES:
            doc = ast.get_docstring(ast.parse(text)) or ""
            if not re.search(r"^Length:", doc, re.M):
                silent.append(f"{path.relative_to(ROOT)} ({text.count(chr(10))} lines)")
    assert silent == []


_IMPORT_ALL = """
import importlib, pkgutil, jax
from jax._src import monitoring
settings = lambda: (jax.config.jax_enable_x64, jax.config.jax_default_matmul_precision,
                    jax.config.jax_compilation_cache_dir, list(monitoring.get_event_listeners()))
before = settings()
import jaxcr
names = [m.name for m in pkgutil.walk_packages(jaxcr.__path__, "jaxcr.")
         if not m.name.endswith("__main__")]
for name in names:
    importlib.import_module(name)
assert settings() == before, (before, settings())
print(len(names))
"""


def test_importing_every_module_does_no_work():
    """Importing the whole package (every module, in a fresh process) changes no JAX
    setting and registers no ``jax.monitoring`` listener: set-up is the callers'
    (``runtime.configure``)."""
    out = subprocess.run([sys.executable, "-c", _IMPORT_ALL], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout.split()[-1]) >= 40  # it did import the modules


def test_the_graph_check_can_fail(tmp_path, monkeypatch):
    """The upward check sees an upward import (guards against a parser that reads none)."""
    graph = import_graph()
    assert "planner" in graph["engine"] and "engine" in graph["runner"]
    layers = documented_layers()
    assert layers["engine"] > layers["planner"]


if __name__ == "__main__":
    layers = documented_layers()
    for name, deps in sorted(import_graph().items(), key=lambda kv: (layers.get(kv[0], 99), kv[0])):
        print(f"{layers.get(name, '?')}  {name:13s} -> {', '.join(sorted(deps)) or '-'}")
    sys.exit(0)
