"""The layering of leafjax/ and tasks/, read from the source with ``ast``: no import cycle, a core that
imports nothing of the I/O and command layers, and few imports inside functions, each saying why.

An import's edge goes to the module it names (``from leafjax import demos``: ``leafjax.demos``); the
implicit import of a package's ``__init__`` is not an edge (it imports nothing that imports back).
Imports under ``if __name__ == "__main__":`` are edges too; those under ``if TYPE_CHECKING:`` (annotations
only, never run) are not.
"""

import ast
from pathlib import Path

from clitools import ROOT

PACKAGES = ("leafjax", "tasks")
CORE = ("types", "networks", "losses", "adapt", "ppo", "rollout", "meta", "leaf", "meta_imitation", "bc", "algorithms")
OUTER = ("cli", "cli_train", "cli_eval", "presets", "trainer", "checkpoint", "logs", "dataset", "runs", "convert",
         "interop", "api", "evaluate", "video")
# the bottom of the core: these import, of leafjax, only the pure types (rollout the policy's log-density too)
BOTTOM = {"networks": set(), "losses": {"types"}, "adapt": {"types"}, "ppo": set(), "rollout": {"types", "networks"}}
MAX_IN_FUNCTIONS = 5


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, ast.Module]:
    return {module_name(p): ast.parse(p.read_text(), str(p))
            for pkg in PACKAGES for p in sorted((ROOT / pkg).glob("*.py"))}


def imported(node: ast.AST, known: set[str]) -> list[str]:
    """The modules of ours an import statement names."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name in known]
    if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
        subs = [f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in known]
        return subs or ([node.module] if node.module in known else [])
    return []


def in_functions(tree: ast.Module) -> list[ast.AST]:
    """Import statements (and ``importlib.import_module`` calls) inside function bodies."""
    found = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    found.append(node)
                elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                      and node.func.attr == "import_module" and fn.name != "import_family"):
                    found.append(node)  # import_family imports a user's module:Class, the registry's feature
    return found


def run_nodes(tree: ast.AST):
    """``ast.walk`` but for the bodies of ``if TYPE_CHECKING:``."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if not (isinstance(child, ast.If) and isinstance(child.test, ast.Name) and child.test.id == "TYPE_CHECKING"):
                todo.append(child)


def graph() -> dict[str, set[str]]:
    trees = modules()
    known = set(trees)
    return {name: {m for node in run_nodes(tree) for m in imported(node, known)} - {name}
            for name, tree in trees.items()}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """One cycle through each strongly connected part with more than one module (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                found.append(sorted(part))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_import_graph_has_no_cycle():
    edges = graph()
    assert len(edges) > 30 and sum(map(len, edges.values())) > 80  # the graph was read
    assert cycles(edges) == []


def test_the_core_imports_no_io_or_command_module():
    edges = graph()
    for name in CORE:
        reached, todo = set(), [f"leafjax.{name}"]
        while todo:  # everything the module imports, directly or through others
            for m in edges[todo.pop()] - reached:
                reached.add(m)
                todo.append(m)
        assert not reached & {f"leafjax.{m}" for m in OUTER}, name
    for name, allowed in BOTTOM.items():
        ours = {m.split(".", 1)[1] for m in edges[f"leafjax.{name}"] if m.startswith("leafjax.")}
        assert ours <= allowed, name


def test_few_imports_inside_functions_each_with_its_reason():
    trees = modules()
    found = [(name, node) for name, tree in trees.items() for node in in_functions(tree)]
    assert len(found) <= MAX_IN_FUNCTIONS, [f"{name}:{node.lineno}" for name, node in found]
    sources = {name: (ROOT / (name.replace(".", "/") + ("/__init__.py" if name in PACKAGES else ".py")))
               .read_text().splitlines() for name in trees}
    for name, node in found:
        lines = sources[name]
        said = lines[node.lineno - 1] + lines[node.lineno - 2]  # the line itself, or a comment above it
        assert "#" in said, f"{name}:{node.lineno}: an import inside a function says why"
