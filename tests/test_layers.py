"""The package's layers, read from the code's own imports: no upward import, no import circle.

Every ``import`` and ``from ... import`` of every module counts, at module level
or inside a function (a lazy import is still a dependency). The layers are the
README's layout section; :data:`LAYERS` is that list, and a test checks the
section names the same packages in the same order.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "uneven"

#: the layers, bottom to top: a module may import from its own layer and the ones below
LAYERS = (
    "core",
    "model",
    "supports",
    "controllers",
    "disturbances",
    "simulation",
    "ocp",
    "scenarios",
    "reports",
    "studies",
    "cli",
)
#: the facade ``uneven/__init__.py`` sits above every layer (it names the public API)
FACADE = "uneven"
#: the facade's aliases: the public module names of the API (each module replaces itself by the real one)
ALIASES = {"uneven.plots": "uneven.reports.plots", "uneven.sweep": "uneven.studies.sweep"}
#: documented exceptions (importer, imported): none
ALLOWED: set[tuple[str, str]] = set()


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The package modules ``name`` imports (``from pkg import sub`` counts as ``pkg.sub`` when that is a module)."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known and "." in target:  # uneven.simulation._engine: a compiled module
                target = target.rpartition(".")[0]
            if target in known and target != name:
                found.add(target)
    return found


def layer_of(name: str) -> int:
    if name == FACADE or name in ALIASES:
        return len(LAYERS)
    top = name.split(".")[1]
    assert top in LAYERS, f"{name}: not in a layer package (one of {', '.join(LAYERS)})"
    return LAYERS.index(top)


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports_of(name, path, known) for name, path in mods.items()}


def test_every_module_is_in_a_layer_package():
    stray = [n for n in modules() if n != FACADE and n not in ALIASES and n.split(".")[1] not in LAYERS]
    assert not stray, f"modules outside the layer packages: {stray}"


def test_the_aliases_are_the_real_modules():
    import importlib

    for alias, real in ALIASES.items():
        assert importlib.import_module(alias) is importlib.import_module(real)
        text = (PACKAGE / f"{alias.split('.')[1]}.py").read_text()
        assert f'sys.modules[__name__] = importlib.import_module("{real}")' in text


@pytest.mark.slow
def test_no_module_imports_a_higher_layer():
    upward = [
        f"{a} (layer {LAYERS[layer_of(a)] if layer_of(a) < len(LAYERS) else FACADE}) imports {b} "
        f"(layer {LAYERS[layer_of(b)] if layer_of(b) < len(LAYERS) else FACADE})"
        for a, deps in graph().items()
        for b in deps
        if layer_of(b) > layer_of(a) and (a, b) not in ALLOWED
    ]
    assert not upward, "upward imports:\n" + "\n".join(sorted(upward))


@pytest.mark.slow
def test_no_module_imports_the_facade():
    # the facade imports every layer lazily; a layer importing it would import everything above itself
    users = sorted(a for a, deps in graph().items() if deps & ({FACADE} | set(ALIASES)))
    assert not users, f"modules importing the facade `uneven`: {users}"


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``g`` (as a closed list of modules), or None (iterative depth-first search)."""
    state: dict[str, int] = {}
    for root in sorted(g):
        if state.get(root):
            continue
        stack = [(root, iter(sorted(g[root])))]
        path = [root]
        state[root] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(child) == 1:
                return path[path.index(child) :] + [child]
            elif not state.get(child):
                state[child] = 1
                stack.append((child, iter(sorted(g.get(child, ())))))
                path.append(child)
    return None


@pytest.mark.slow
def test_no_import_circle():
    g = graph()
    # a package's __init__ re-exporting its modules, and those modules importing siblings by
    # their full names, is not a circle between modules: drop the edges into the package itself
    # from its own members
    pruned = {a: {b for b in deps if not a.startswith(b + ".")} for a, deps in g.items()}
    cycle = find_cycle(pruned)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_upward_check_sees_a_lazy_import(tmp_path):
    fake = tmp_path / "uneven" / "model"
    fake.mkdir(parents=True)
    (fake / "x.py").write_text("def f():\n    from uneven.cli import main\n")
    found = imports_of("uneven.model.x", fake / "x.py", {"uneven.model.x", "uneven.cli"})
    assert found == {"uneven.cli"}
    assert layer_of("uneven.cli") > layer_of("uneven.model.x")


def test_readme_layout_section_names_the_layers_in_order():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Layout", 1)[1].split("\n## ", 1)[0]
    named = re.findall(r"`uneven\.(\w+)`", section)
    order = [n for n in dict.fromkeys(named) if n in LAYERS]
    assert order == list(LAYERS), f"README layout section lists {order}, the layers are {list(LAYERS)}"
    for package in PACKAGE.iterdir():
        if package.is_dir() and (package / "__init__.py").exists():
            assert f"`uneven.{package.name}`" in section, f"uneven.{package.name} is not in the README's layout section"


@pytest.mark.parametrize("limit", [500])
def test_no_module_is_over_the_size_limit(limit):
    # the README's layout section says why a module may be longer: such a module is listed there with "(long: ...)"
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Layout", 1)[1].split("\n## ", 1)[0]
    long = [n for n, p in modules().items() if len(p.read_text().splitlines()) > limit and f"{n} (long:" not in section]
    assert not long, f"modules over {limit} lines without a reason in the README's layout section: {long}"
