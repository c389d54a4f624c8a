"""The package's import structure (issue 14 item 4, "an acyclic house").

* the import-linter contracts of pyproject.toml (``[tool.importlinter]``: the layers, no
  cycle between siblings, the CLI's own layers) hold;
* no import cycle runs through uamqp's modules, counting the imports inside functions, which
  hid the circles of the CLI and of the sweeps;
* no module imports another one's private ``_name``;
* and both checks do fail when a cycle is added (a copy of the package with one more import).
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ALLOWED_CYCLE_EDGES: dict[tuple[str, str], str] = {}
"""Imports left out of the cycle check, each with the reason; an entry whose import is gone
fails :func:`test_every_allowed_cycle_edge_is_still_an_import` (delete it then)."""

ALLOWED_PRIVATE_IMPORTS: dict[tuple[str, str], str] = {}
"""``(importing module, private name)`` pairs still allowed, each with the reason."""


# -- the import graph, from the source ---------------------------------------------------------
def package_modules(src: Path, package: str = "uamqp") -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of ``src/package``."""
    out = {}
    for f in sorted((src / package).rglob("*.py")):
        parts = list(f.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def _resolve(name: str, modules: Mapping[str, Path]) -> str | None:
    """The deepest module of ``modules`` that ``name`` (a module or a module's attribute)
    lies in."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imports_of(module: str, path: Path, modules: Mapping[str, Path]
                ) -> Iterable[tuple[str, ast.ImportFrom | ast.Import]]:
    """(imported module, import node) of every import in the file, at any depth."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            target = _resolve(t, modules)
            if target is not None and target != module:
                yield target, node


def import_graph(src: Path, package: str = "uamqp") -> dict[str, set[str]]:
    """Module -> the package's modules it imports, at module level or inside a function (an
    import of ``pkg.mod`` counts for ``pkg.mod``, not for the package ``pkg`` it runs)."""
    modules = package_modules(src, package)
    return {m: {t for t, _ in _imports_of(m, f, modules)} for m, f in modules.items()}


def import_cycles(graph: Mapping[str, set[str]],
                  ignored: Iterable[tuple[str, str]] = ()) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), without the
    ``ignored`` (importer, imported) edges; each sorted, the list sorted."""
    skip = set(ignored)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if (v, w) in skip:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(cycles)


def private_imports(src: Path, package: str = "uamqp") -> set[tuple[str, str]]:
    """(importing module, name) of every ``from <package module> import _name``."""
    modules = package_modules(src, package)
    out = set()
    for m, f in modules.items():
        for _, node in _imports_of(m, f, modules):
            if isinstance(node, ast.ImportFrom):
                out |= {(m, a.name) for a in node.names
                        if a.name.startswith("_") and not a.name.startswith("__")}
    return out


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """import-linter's ``lint_imports`` on the package under ``root`` with its
    pyproject.toml, in a fresh interpreter (the one found first on PYTHONPATH)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root), *filter(None, [env.get("PYTHONPATH")])])
    code = ("import sys; from importlinter.cli import lint_imports; "
            "sys.exit(lint_imports('pyproject.toml', no_cache=True, no_logo=True))")
    return subprocess.run([sys.executable, "-c", code], cwd=root, env=env,
                          capture_output=True, text=True, timeout=300)


# -- the checks on the package ------------------------------------------------------------------
def test_the_import_linter_contracts_hold():
    r = lint_imports(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout, r.stdout


def test_no_import_cycle_counting_imports_inside_functions():
    cycles = import_cycles(import_graph(ROOT), ALLOWED_CYCLE_EDGES)
    assert cycles == [], f"import cycles (imports inside functions count): {cycles}"


def test_every_allowed_cycle_edge_is_still_an_import():
    graph = import_graph(ROOT)
    stale = [e for e in ALLOWED_CYCLE_EDGES if e[1] not in graph.get(e[0], set())]
    assert stale == [], f"no longer imported, delete from ALLOWED_CYCLE_EDGES: {stale}"


def test_no_private_name_is_imported_from_another_module():
    found = private_imports(ROOT)
    assert found - set(ALLOWED_PRIVATE_IMPORTS) == set()
    stale = set(ALLOWED_PRIVATE_IMPORTS) - found
    assert stale == set(), f"no longer imported, delete from ALLOWED_PRIVATE_IMPORTS: {stale}"


def test_nothing_below_the_cli_imports_it():
    graph = import_graph(ROOT)
    up = sorted((m, t) for m, ts in graph.items() if not m.startswith("uamqp.cli")
                for t in ts if t.startswith("uamqp.cli"))
    assert up == []
    commands = [m for m in graph if m.startswith("uamqp.cli.")
                and m not in ("uamqp.cli.main", "uamqp.cli.__main__")]
    assert [m for m in commands if "uamqp.cli.main" in graph[m]] == []


# -- and they can fail ---------------------------------------------------------------------------
def test_the_cycle_finder_on_a_small_graph():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e"}}
    assert import_cycles(g) == [["a", "b", "c"]]
    assert import_cycles(g, [("c", "a")]) == []


def test_both_checks_fail_on_a_cycle_hidden_in_a_function(tmp_path):
    """A copy of the package where reports/progress.py imports the ``run`` command inside a
    function (that command imports reports.progress): a cycle, and an import running up
    from the reports to the CLI."""
    shutil.copytree(ROOT / "uamqp", tmp_path / "uamqp",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    progress = tmp_path / "uamqp" / "reports" / "progress.py"
    progress.write_text(progress.read_text(encoding="utf-8")
                        + "\n\ndef _command():\n    from uamqp.cli.run import cmd_run\n\n"
                        "    return cmd_run\n", encoding="utf-8")

    cycles = import_cycles(import_graph(tmp_path), ALLOWED_CYCLE_EDGES)
    assert any({"uamqp.cli.run", "uamqp.reports.progress"} <= set(c) for c in cycles), cycles

    r = lint_imports(tmp_path)
    assert r.returncode != 0, r.stdout
    assert "uamqp.reports.progress -> uamqp.cli.run" in r.stdout, r.stdout
    assert "BROKEN" in r.stdout
