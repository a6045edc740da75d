"""The package's layering: no module reaches into another module's private names, and the imports
between its modules (those inside functions included) form no circle."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "vpush_lib"
#: Private names of other libraries the package uses on purpose, each with its reason.
THIRD_PARTY = {"_last_obs": "SB3's learner state: set to None so that a resume without saved environments resets them"}


def _modules():
    return {f.stem: ast.parse(f.read_text()) for f in sorted(PKG.glob("*.py"))}


def _defined_private(tree) -> set[str]:
    """Private names a module defines: functions, classes, assignments and self._x attributes."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name.startswith("_"):
            out.add(node.name)
        elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and isinstance(node.ctx, ast.Store):
            out.add(node.attr)
        elif isinstance(node, ast.Name) and node.id.startswith("_") and isinstance(node.ctx, ast.Store):
            out.add(node.id)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.add(node.target.id)
        elif (isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name))
              and getattr(node.func, "attr", getattr(node.func, "id", "")) in ("setattr", "__setattr__")
              and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)):
            out.add(str(node.args[1].value))  # object.__setattr__(self, "_x", ...) in a frozen dataclass
    out |= {n.target.id for n in ast.walk(tree) if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    return {n for n in out if n.startswith("_")}


def test_no_module_uses_another_modules_private_names():
    mods = _modules()
    bad = []
    for name, tree in mods.items():
        own = _defined_private(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                    continue
                if node.attr not in own and node.attr not in THIRD_PARTY:
                    bad.append(f"{name}.py:{node.lineno} {ast.unparse(node)}")
            if isinstance(node, ast.ImportFrom) and node.level >= 1:
                bad += [f"{name}.py:{node.lineno} imports {a.name}" for a in node.names if a.name.startswith("_")]
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_imports_between_modules_form_no_circle():
    mods = _modules()
    graph = {m: set() for m in mods}
    for name, tree in mods.items():
        for node in ast.walk(tree):  # top-level and function-level imports alike
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    graph[name].add(node.module.split(".")[0])
                else:
                    graph[name] |= {a.name for a in node.names if a.name in mods}
    graph = {m: {d for d in deps if d in mods and d != m and d != "__init__"} for m, deps in graph.items()}
    state, cycle = {}, []

    def visit(m, path):
        state[m] = "open"
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                cycle.append(path + [m, d])
            elif d not in state:
                visit(d, path + [m])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycle, "import circles: " + "; ".join(" -> ".join(c) for c in cycle)
