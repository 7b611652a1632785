"""ruff and mypy stay clean on the package, the tests and the benchmarks (settings in pyproject.toml)."""

import ast
import re
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT


@pytest.mark.parametrize("command", [
    [sys.executable, "-m", "ruff", "check", "pogc", "tests", "bench"],
    [sys.executable, "-m", "mypy"],
], ids=["ruff", "mypy"])
def test_linters_are_clean(command):
    module = command[2]
    if shutil.which(module) is None and subprocess.run([sys.executable, "-m", module, "--version"],
                                                       capture_output=True).returncode != 0:
        pytest.skip(f"{module} is not installed (pip install '.[test]')")
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


# A clock read in a test: what a timed assertion is made of.  A subprocess's `timeout=` is a hang guard
# (it fails only when a program never answers) and stays; the fuzz harness times its cases for bench/fuzz.py.
_CLOCKS = re.compile(r"\btime\.(perf_counter|monotonic|time|process_time|thread_time)\b|\btimeit\b"
                     r"|\bpytest-timeout\b|@pytest\.mark\.timeout")


def test_no_test_asserts_on_wall_clock_time():
    """Timed assertions fail on a busy machine (three fuzz cases at 10 s each did, #31): bound work by counts
    or by pogc's own limits, and keep time budgets in bench/."""
    offenders = [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
                 for path in sorted((ROOT / "tests").rglob("*.py"))
                 if path.name not in ("fuzzing.py", "fuzzing_surfaces.py", "test_lint.py")
                 for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
                 if _CLOCKS.search(line)]
    assert offenders == []


def test_the_clock_rule_sees_a_clock():
    assert _CLOCKS.search("    start = time.perf_counter()") and _CLOCKS.search("assert time.monotonic() - t < 1")


LONGEST_FUNCTION = 80  # lines, the decorators and docstring included (#23); complexity is ruff's C901 (20)


def long_functions(paths) -> list[str]:
    found = []
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                if node.end_lineno - start + 1 > LONGEST_FUNCTION:
                    found.append(f"{path.name}:{node.lineno} {node.name} ({node.end_lineno - start + 1} lines)")
    return found


def test_no_function_of_the_package_is_longer_than_a_screen():
    assert long_functions(sorted((ROOT / "pogc").rglob("*.py"))) == []


def test_the_length_rule_sees_a_long_function(tmp_path):
    planted = tmp_path / "long.py"
    planted.write_text("def f():\n" + "    x = 1\n" * LONGEST_FUNCTION + "\n\ndef g():\n    return 1\n")
    assert long_functions([planted]) == [f"long.py:1 f ({LONGEST_FUNCTION + 1} lines)"]


def _tuple_names(function) -> set[str]:
    """The names a function binds to a tuple: annotated `tuple[...]`, or given `()`, `(a, b)` or `tuple(...)`."""
    def is_tuple(value) -> bool:
        return isinstance(value, ast.Tuple) or (
            isinstance(value, ast.Call) and getattr(value.func, "id", "") == "tuple")
    names = set()
    for node in ast.walk(function):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and (
                ast.unparse(node.annotation).startswith("tuple") or (node.value is not None and is_tuple(node.value))):
            names.add(node.target.id)
        if isinstance(node, ast.Assign) and is_tuple(node.value):
            names.update(target.id for target in node.targets if isinstance(target, ast.Name))
    return names


def tuples_grown_in_loops(paths) -> list[str]:
    """`t += ...` on a tuple inside a loop: each step copies the whole tuple, a quadratic no call count sees
    (the energy terms at 100 000 states spent 18 s in one, #50)."""
    found = []

    def visit(node, names, in_loop, path):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            if (in_loop and isinstance(child, ast.AugAssign) and isinstance(child.op, ast.Add)
                    and isinstance(child.target, ast.Name) and child.target.id in names):
                found.append(f"{path.name}:{child.lineno} {ast.unparse(child)[:60]}")
            visit(child, names, in_loop or isinstance(child, (ast.For, ast.While)), path)

    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(node, _tuple_names(node), False, path)
    return found


def test_no_tuple_of_the_package_grows_in_a_loop():
    assert tuples_grown_in_loops(sorted((ROOT / "pogc").rglob("*.py"))) == []


def test_the_growth_rule_sees_a_growing_tuple(tmp_path):
    planted = tmp_path / "grow.py"
    planted.write_text("def f(xs):\n    t: tuple[int, ...] = ()\n    for x in xs:\n        t += (x,)\n"
                       "    return t\n\n\ndef g(xs):\n    t = []\n    for x in xs:\n        t += [x]\n    return t\n")
    assert tuples_grown_in_loops([planted]) == ["grow.py:4 t += (x,)"]


def test_the_product_cites_nothing_outside_it():
    """A user of the package has its docs, models and sources, not the project's design notes beside it."""
    outside = re.compile("|".join(("[.][.]/shared/(design|paper)", "ENGINE-FULL[.]md", "TARGETS-note[s]",
                                   "STYLE[.]md")))
    paths = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "models").rglob("*.pog"),
             *(ROOT / "pogc").rglob("*.py"), *(ROOT / "templates").rglob("*.j2"), *(ROOT / "tests").rglob("*.py"),
             *(ROOT / "tests").rglob("*.pog")]
    found = [f"{path.relative_to(ROOT)}:{n}" for path in paths
             for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1) if outside.search(line)]
    assert found == []
