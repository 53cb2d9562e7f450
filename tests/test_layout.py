"""The package layout: no import cycles among the modules of PACKAGES, counting the imports inside
functions as well as those at the top, so that each module can be read and moved with only what it
depends on (a package's __init__, which Python runs before any of its submodules, is an edge only
where a module imports it by name); and no module, test or not, reads another object's underscore
attributes."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["fx", "render", "effects"]  # folders under ROOT, each a package; the graph spans all of them


def module_names(packages=PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file under the packages."""
    names = {}
    for package in packages:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            names[".".join(parts)] = path
    return names


def imported(name: str, path: Path, known: set) -> set[str]:
    """The modules in `known` that the module imports anywhere in its body."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package, one level up per extra dot
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            # `from a import b` names the submodule a.b where there is one, else a's attribute b
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        else:
            continue
        found.update(target for target in targets if target in known and target != name)
    return found


def import_graph(packages=PACKAGES) -> dict[str, set[str]]:
    names = module_names(packages)
    return {name: imported(name, path, set(names)) for name, path in names.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_checker_finds_a_cycle_and_reads_lazy_imports():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    graph = import_graph()
    assert "fx.bench.timing" in graph["fx.bench.speed"]  # a top-level import
    assert "fx.bench.report" in graph["fx.bench"]  # an import inside a function


def test_no_import_cycles():
    assert cycles(import_graph()) == []


PUBLIC_UNDERSCORED = {"os._exit"}  # documented public API despite the underscore (exit without cleanup)


def private_reads(folders=(*PACKAGES, "tests")) -> list[str]:
    """Every `x._name` whose x is not self or cls (nor in PUBLIC_UNDERSCORED), as "file:line expression"."""
    found = []
    for folder in folders:
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                    if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")) and (
                        ast.unparse(node) not in PUBLIC_UNDERSCORED
                    ):
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno} {ast.unparse(node)}")
    return found


def test_nothing_reads_another_objects_private_attributes():
    assert private_reads() == []
