"""The package's layering: no module reaches into another module's private names, the imports
between its modules (those inside functions included) form no circle, and no module imports from
a higher floor than its own (the floors of ``vpush_lib/__init__.py`` and ../shared/design/layout.md)."""

import ast
import importlib
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "vpush_lib"
#: Private names of other libraries the package uses on purpose, each with its reason.
THIRD_PARTY = {"_last_obs": "SB3's learner state: set to None so that a resume without saved environments resets them"}
#: The floor of each top-level module and subpackage: a module imports only from its own floor or lower.
FLOORS = {
    "": 0, "_lazy": 0, "errors": 0, "origins": 0, "paths": 0, "provenance": 0, "settings": 0,  # "" is vpush_lib/__init__.py (ENV_ID)
    "sim": 1,
    "envs": 2,
    "learning": 3,
    "trials": 4,
    "decoding": 5,
    "control": 6, "human": 6, "experiments": 6,
    "report": 7,
    "decode": 8, "cli": 8, "cli_options": 8, "__main__": 8,
}


def _name(f: Path) -> str:
    """``sim.robot`` for vpush_lib/sim/robot.py, ``sim`` for vpush_lib/sim/__init__.py, ``""`` for the top."""
    parts = list(f.relative_to(PKG).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules():
    return {_name(f): ast.parse(f.read_text()) for f in sorted(PKG.rglob("*.py")) if "data" not in f.parts}


def _is_package(name: str) -> bool:
    return (PKG / name.replace(".", "/") / "__init__.py").is_file() if name else True


def _imports(name: str, tree) -> list[tuple[int, str]]:
    """``(line, module)`` of each import of a package module (relative imports; top-level and inside
    functions alike), the module in the naming of :func:`_name`."""
    own = name if _is_package(name) else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level >= 1:
            base = own.split(".") if own else []
            base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
            target = ".".join(base + (node.module.split(".") if node.module else []))
            subs = [f"{target}.{a.name}".lstrip(".") for a in node.names]
            found = [s for s in subs if (PKG / (s.replace(".", "/") + ".py")).is_file() or _is_package(s)]
            out += [(node.lineno, s) for s in found] or [(node.lineno, target)]
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            out += [(node.lineno, m[len("vpush_lib."):] if m != "vpush_lib" else "")
                    for m in mods if m == "vpush_lib" or m.startswith("vpush_lib.")]
    return out


def _floor(name: str) -> int:
    return FLOORS[name.split(".")[0]]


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
                    bad.append(f"vpush_lib.{name}:{node.lineno} {ast.unparse(node)}")
            if isinstance(node, ast.ImportFrom) and node.level >= 1:
                bad += [f"vpush_lib.{name}:{node.lineno} imports {a.name}" for a in node.names if a.name.startswith("_")]
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_imports_between_modules_form_no_circle():
    mods = _modules()
    graph = {m: {d for _, d in _imports(m, tree) if d in mods and d != m} for m, tree in mods.items()}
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


def test_every_module_has_a_floor():
    missing = sorted(m for m in _modules() if m.split(".")[0] not in FLOORS)
    assert not missing, f"modules without a floor in FLOORS: {missing}"


def test_no_module_imports_from_a_higher_floor():
    bad = []
    for name, tree in _modules().items():
        for line, dep in _imports(name, tree):
            if _floor(dep) > _floor(name):
                bad.append(f"vpush_lib.{name or '__init__'}:{line} (floor {_floor(name)}) imports "
                           f"vpush_lib.{dep} (floor {_floor(dep)})")
    assert not bad, "imports from a higher floor:\n" + "\n".join(bad)


def test_the_floor_check_sees_relative_and_absolute_imports():
    tree = ast.parse("from ..control import wbc\nfrom ..decoding.scores import r2\nfrom .. import ENV_ID\n"
                     "import vpush_lib.report.plots\ndef f():\n    from . import push_env\n")
    assert sorted(d for _, d in _imports("envs.reference_states", tree)) == [
        "", "control.wbc", "decoding.scores", "envs.push_env", "report.plots"]


def test_every_module_lists_its_public_names():
    bad = [m for m, tree in _modules().items() if m.split(".")[-1] not in ("", "__main__")
           and not any(isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in n.targets)
                       for n in tree.body)]
    assert not bad, f"modules without __all__: {bad}"


@pytest.mark.parametrize("package", sorted(m for m in _modules() if _is_package(m)))
def test_package_names_resolve(package):
    mod = importlib.import_module("vpush_lib" + (f".{package}" if package else ""))
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, f"vpush_lib.{package}.__all__ names nothing for {missing}"


#: The private names tests may reach, each a seam a white-box test needs: (test file, attribute, why).
PRIVATE_SEAMS = {
    ("tests/test_cli.py", "_actions"): "argparse keeps its subparsers there",
    ("tests/decoding/test_mjmpc.py", "_solve_qp"): "counts the DAQP fallback of solve()",
    ("tests/decoding/test_mjmpc.py", "_bounded"): "plants a wrong active-set guess in solve()'s warm start",
    ("tests/control/test_wbc.py", "_mask"): "plants a wrong working set in the QP tick",
    ("tests/control/test_wbc.py", "_side"): "plants a wrong working set in the QP tick",
}


def test_tests_reach_no_private_name_but_the_listed_seams():
    """Tests use the library's public names; the few white-box seams are listed above, with a reason
    (an attribute, or a name handed as a string to setattr or monkeypatch)."""
    root = Path(__file__).resolve().parent
    found = set()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                found.add((rel, node.attr))
            if isinstance(node, ast.Call):  # a private name handed over as a string (setattr, monkeypatch)
                found |= {(rel, a.value) for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)
                          and a.value[:1] == "_" and a.value[1:2].isalpha() and a.value.isidentifier()}
    assert found - set(PRIVATE_SEAMS) == set(), f"private reach-ins: {sorted(found - set(PRIVATE_SEAMS))}"
    assert set(PRIVATE_SEAMS) - found == set(), f"seams no test uses any more: {sorted(set(PRIVATE_SEAMS) - found)}"


#: A module over this many lines holds more than one concept (../shared/design/layout.md).
MAX_MODULE_LINES = 550  # issue 49


def test_no_module_is_over_550_lines():
    long = {str(f.relative_to(PKG)): n for f in sorted(PKG.rglob("*.py")) if (n := len(f.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them along their concepts): {long}"


#: Modules a trial's code imports that cannot change a trial: the package's plumbing, the reading
#: and writing of trial tables, and the max-impulse scan (its results enter a collection only as
#: settings, which the key holds).
NOT_SHAPING = {"": "ENV_ID", "_lazy": "lazy imports", "errors": "exception classes", "origins": "where files come from",
               "paths": "folders", "provenance": "the key itself", "settings": "settings enter the key as values",
               "trials.store": "reads and writes tables", "learning.evaluate": "the max-impulse scan",
               "learning.quality": "the max-impulse scan's summary"}


def _closure(root: str, modules: dict) -> set[str]:
    """The package modules ``root`` imports, directly or through others (imports inside functions too)."""
    seen, todo = set(), [root]
    while todo:
        name = todo.pop()
        if name not in seen and name in modules:
            seen.add(name)
            todo += [m for _, m in _imports(name, modules[name])]
    return seen


@pytest.mark.parametrize("code, root", [("TRIAL_CODE", "trials.rollouts"), ("CONTROLLER_CODE", "control.controller")])
def test_a_trial_key_names_every_module_that_shapes_the_trial(code, root):
    """A committed trial table is reused while its key matches (issue 48): the sources in the key,
    ``provenance.TRIAL_CODE`` for the policies' trials and ``CONTROLLER_CODE`` for the engineered
    controller's, cover every package module the trial loop imports (the policy's rollout, the
    controller that plans and balances in the loop), but for the plumbing of :data:`NOT_SHAPING`."""
    from vpush_lib import provenance

    parts = [p.removesuffix(".py").replace("/", ".") for p in getattr(provenance, code) if not p.endswith(".csv")]
    covered = lambda m: any(m == p or m.startswith(p + ".") for p in parts)  # noqa: E731
    missing = sorted(m for m in _closure(root, _modules()) if not covered(m) and m not in NOT_SHAPING)
    assert not missing, f"{code} leaves out modules that {root} imports: {missing} (a change there would reuse stale trials)"
