"""The package's import graph (issue 17): no module imports, at run time, a module that imports it
back, directly or through others; none imports from a layer above its own (LAYERS); and no
private name (leading underscore) is imported from another module. Imports under
`if TYPE_CHECKING:` are not run and do not count."""

from __future__ import annotations

import ast
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1] / "src" / "fwguide"


def _module_name(path: Path) -> str:
    name = ".".join(("fwguide",) + path.relative_to(SOURCE).with_suffix("").parts)
    return name.removesuffix(".__init__")


MODULES = {_module_name(p): p for p in SOURCE.rglob("*.py")}


def _runtime_imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module, names) of every import that runs, type-checking-only blocks left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped = {id(node) for block in ast.walk(tree) if isinstance(block, ast.If)
               and isinstance(block.test, ast.Name) and block.test.id == "TYPE_CHECKING"
               for node in ast.walk(block)}
    found = []
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("fwguide"):
            found.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            found += [(a.name, []) for a in node.names if a.name.startswith("fwguide")]
    return found


def _graph() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {name: set() for name in MODULES}
    for name, path in MODULES.items():
        for module, names in _runtime_imports(path):
            # `from fwguide.sim import fused` imports the submodule, not the package's body.
            targets = {f"{module}.{n}" for n in names if f"{module}.{n}" in MODULES} or {module}
            edges[name] |= {t for t in targets if t in MODULES and t != name}
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    assert _cycles(_graph()) == []


def test_the_circle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_private_name_is_imported_from_another_module():
    private = [(name, module, n) for name, path in MODULES.items() for module, names in _runtime_imports(path)
               for n in names if n.startswith("_") and not n.startswith("__")]
    assert private == []


LAYERS = (
    ("geometry", ("fwguide", "fwguide.atomic", "fwguide.compiled", "fwguide.figures", "fwguide.files", "fwguide.frames", "fwguide.messages", "fwguide.numerics", "fwguide.wind",
                  "fwguide.rotations", "fwguide.turbulence", "fwguide.paths")),
    ("plants", ("fwguide.plants",)),
    ("guidance", ("fwguide.guidance",)),
    ("sensing", ("fwguide.sensing", "fwguide.targets", "fwguide.maps", "fwguide.flightlogs")),
    ("tracking", ("fwguide.tracking",)),
    ("engine", ("fwguide.sim",)),
    ("scenario", ("fwguide.scenario", "fwguide.missions", "fwguide.scenario_paths", "fwguide.scenario_plant", "fwguide.scenario_ranges", "fwguide.build",
                  "fwguide.scenario_tracking", "fwguide.scenarios")),
    ("experiments", ("fwguide.experiments",)),
    ("cli", ("fwguide.cli", "fwguide.cli_batch", "fwguide.cli_mission", "fwguide.cli_geolocate", "fwguide.cli_score", "fwguide.cli_io", "fwguide.interrupts",
             "fwguide.console",
             "fwguide.__main__")),
)
"""The layers, lowest first (README's package map): a module imports only from its own layer or below."""


def _layer(module: str) -> int:
    """The layer of a module: the longest prefix that names it (a package covers its modules; the
    top package `fwguide` only itself, its __version__); -1 for none."""
    best, depth = -1, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            covers = module == prefix or (prefix != "fwguide" and module.startswith(prefix + "."))
            if covers and prefix.count(".") > depth:
                best, depth = index, prefix.count(".")
    return best


def test_every_module_has_a_layer():
    assert [name for name in MODULES if _layer(name) < 0] == []


def test_no_module_imports_from_a_layer_above_it():
    upward = [(a, LAYERS[_layer(a)][0], b, LAYERS[_layer(b)][0]) for a, targets in _graph().items() for b in targets
              if _layer(b) > _layer(a)]
    assert upward == []


def test_the_layer_check_sees_an_upward_import():
    assert _layer("fwguide.sim.engine") > _layer("fwguide.tracking.provider") > _layer("fwguide.guidance.smc")
    assert _layer("fwguide.cli_batch") == len(LAYERS) - 1 and _layer("fwguide.frames") == 0
    assert _layer("fwguide.unmapped") == -1
