"""The shape of the code: no import cycles, no oversized module, no oversized function.

Every import counts, function-local ones included: a local import hides a cycle, it does not
remove it. Exceptions are listed here with their reason, so that one is never silent.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import loaded_by

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("exuchair", "ocp", "validation")
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80

# "module.function": reason. Keep this empty unless a function cannot be split without harm.
FUNCTION_EXCEPTIONS: dict[str, str] = {}
# "module": reason.
MODULE_EXCEPTIONS: dict[str, str] = {}


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            mods[name.removesuffix(".__init__")] = path
    return mods


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(name: str, node: ast.ImportFrom) -> str:
    """Absolute module named by a (possibly relative) ``from ... import``."""
    if not node.level:
        return node.module or ""
    base = name.split(".")
    if not _is_package(name):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(name: str) -> set[str]:
    """Project modules that module ``name`` imports, anywhere in its body."""
    found = set()
    for node in ast.walk(ast.parse(MODULES[name].read_text())):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(name, node)
            targets = [f"{module}.{a.name}" for a in node.names if f"{module}.{a.name}" in MODULES]
            targets.append(module)
        for target in targets:
            # importing a.b.c runs a, a.b and a.b.c
            parts = target.split(".")
            for i in range(1, len(parts) + 1):
                prefix = ".".join(parts[:i])
                if prefix in MODULES and prefix != name:
                    found.add(prefix)
    return found


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every back edge of a depth-first walk of ``graph``, as the cycle it closes."""
    cycles, state = [], {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if m.startswith(n + "."):
                continue  # a submodule importing its own package
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    return cycles


def test_no_import_cycles():
    cycles = find_cycles({m: _imports(m) for m in MODULES})
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_cycle_detector():
    """The detector finds a three-module circle, and ignores a submodule importing its package."""
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"p": {"p.x"}, "p.x": {"p"}}) == []
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_imports_see_function_local_imports():
    """A function-local import counts: ocp modules import exuchair.params somewhere."""
    assert "exuchair.params" in set().union(*(_imports(m) for m in MODULES if m.startswith("ocp")))


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_size(name):
    lines = len(MODULES[name].read_text().splitlines())
    if name in MODULE_EXCEPTIONS:
        pytest.skip(MODULE_EXCEPTIONS[name])
    assert lines <= MAX_MODULE_LINES, f"{name}: {lines} lines (limit {MAX_MODULE_LINES})"


def _long_functions(name: str) -> dict[str, int]:
    """Functions of module ``name`` over the limit, with their length in lines."""
    out = {}
    for node in ast.walk(ast.parse(MODULES[name].read_text())):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            length = node.end_lineno - first + 1
            if length > MAX_FUNCTION_LINES:
                out[f"{name}.{node.name}"] = length
    return out


@pytest.mark.parametrize("name", sorted(MODULES))
def test_function_size(name):
    long = {k: n for k, n in _long_functions(name).items() if k not in FUNCTION_EXCEPTIONS}
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_exceptions_name_real_code():
    """A listed exception must still exist and still need its exception."""
    for key in FUNCTION_EXCEPTIONS:
        module = key.rsplit(".", 1)[0]
        assert module in MODULES and key in _long_functions(module), key
    for module in MODULE_EXCEPTIONS:
        assert len(MODULES[module].read_text().splitlines()) > MAX_MODULE_LINES, module


# Start-up weight: what a command imports before it does anything (README, performance). The
# heavy libraries load where they are used, so the package and the replay start fast.
HEAVY = ("casadi", "exudyn", "matplotlib", "scipy", "tqdm", "PIL", "opensim", "distributed")
STARTUP = {
    "exuchair": set(),  # the package itself: nothing heavy
    "exuchair.replay": {"exudyn"},  # matplotlib only for --report; CasADi never (below)
    "ocp.solve": {"casadi"},  # matplotlib only for --plot
}


@pytest.mark.parametrize("module", sorted(STARTUP))
def test_startup_imports(module):
    assert loaded_by(module, HEAVY) == STARTUP[module]


def test_a_replay_never_loads_casadi():
    """Not at import, and not while it runs: the four-bar at a point in Python's math, the
    surface by its numpy cells (exuchair.kinematics, exuchair.ema; 0.03 s of start-up)."""
    code = ("import runpy, sys; sys.argv = ['replay', 'results/ocp/result_B2_1.75_1.0.npz', '--json']\n"
            "try:\n    runpy.run_module('exuchair.replay', run_name='__main__')\n"
            "except SystemExit as e:\n    assert e.code == 0, e.code\n"
            "print('casadi' in sys.modules)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split()[-1] == "False"
