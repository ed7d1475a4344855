"""The structure, checked: the layers (import-linter), the lint (ruff), where imports
live, how long a function may grow, and that the paths and modules the README and the
code's text name exist."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from reentry.warm import PACKAGES  # the packages pyproject installs, byte-compiled at install

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
TREES = PACKAGES + ("bench", "tests", "tools")

# Function-local imports stay only where importing at the top would cost every user for
# the sake of a few: the command table (`reentry --help` imports no command), and the
# optional or picture-only dependencies, imported where they are used.
LOCAL_IMPORT_FILES = {"reentry/cli.py": "the command table imports a command when it runs"}
LOCAL_IMPORT_MODULES = {
    "matplotlib": "pictures only (--png): ~0.3 s and a backend choice at import",
    "pyarrow": "Parquet (the log export, the campaigns' runs): an import the other commands do not pay",
    "evdev": "optional extra (joystick), Linux only",
    "cryptography": "optional extra (secure-setup)",
    "rerun_cli": "the viewer's binary, when a viewer is asked for",
    "textual.drivers": "the terminal driver of the console's own platform",
    "contourpy": "the footprint's outline: 0.13 s of a guidance node's start, before it "
    "can join, for a footprint that comes after its first command",
    "flightlog.views": "rerun and the kernels: 0.5 s of a recorder's start, which a "
    "recorder without --rrd does not pay (a restarted one rejoins within a second)",
}

# Functions of the packages over 100 lines (as formatted), each with why it stays whole.
# Benchmarks and system tests are scripts read top to bottom, and are not held to it.
LONG_FUNCTIONS = {
    (
        "simnode/physics/integrate.py",
        "advance",
    ): "the compiled inner loop: numba inlines one body; split, it would cost calls per step",
    (
        "simnode/scenario.py",
        "parse",
    ): "one pass over the file's sections, each check in the order an error names it",
    (
        "simnode/scenario.py",
        "_vehicle",
    ): "one [vehicle] section: preset or custom, every field bounded where it is read",
    (
        "guidance_node/fnpeg.py",
        "steer_predictor_corrector",
    ): "one guidance cycle: range, lateral logic, limits and the terminal phase in order",
    ("flightlog/resim.py", "resim"): "the re-flight and its comparison, message by message",
    ("reentry/montecarlo.py", "fly"): "one dispersed closed-loop run, as the nodes fly it",
    ("reentry/soak.py", "soak"): "the soak's processes, their watch and their shutdown",
    ("reentry/scenariogen.py", "generate"): "one scenario's draws, in the order the seed fixes",
}
MAX_LINES = 100


def _py_files(trees=TREES):
    for d in trees:
        yield from sorted((ROOT / d).rglob("*.py"))


def _run(*cmd):
    return subprocess.run(
        [str(c) for c in cmd], cwd=ROOT, capture_output=True, text=True, timeout=300
    )


def test_the_layers_hold():
    """contract < physics < nodes (independent) < flight log < applications; no cycles
    between the modules of a package (.importlinter)."""
    r = _run(BIN / "lint-imports", "--no-cache")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "BROKEN" not in r.stdout and r.stdout.count("KEPT") == 3


def test_ruff_lint_is_clean():
    r = _run(BIN / "ruff", "check", "--output-format", "concise", ".")
    assert r.returncode == 0, r.stdout[-3000:]


def test_ruff_format_is_clean():
    r = _run(BIN / "ruff", "format", "--check", ".")
    assert r.returncode == 0, r.stdout[-3000:]


def test_imports_live_at_the_top_of_the_module():
    found = []
    for f in _py_files(PACKAGES):
        rel = f.relative_to(ROOT).as_posix()
        if rel in LOCAL_IMPORT_FILES:
            continue
        for fn in ast.walk(ast.parse(f.read_text())):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom):
                    # `from a import b` imports a.b when b is a module
                    names = [f"{node.module}.{a.name}" for a in node.names]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                else:
                    continue
                for name in names:
                    ok = any(name == m or name.startswith(m + ".") for m in LOCAL_IMPORT_MODULES)
                    if not ok:
                        found.append(f"{rel}:{node.lineno} {fn.name}: {name}")
    assert not found, "function-local imports:\n" + "\n".join(found)


def test_no_function_over_100_lines_but_the_listed_ones():
    long = {}
    for f in _py_files(PACKAGES):
        rel = f.relative_to(ROOT).as_posix()
        for fn in ast.walk(ast.parse(f.read_text())):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = fn.end_lineno - fn.lineno + 1
                if n > MAX_LINES:
                    long[(rel, fn.name)] = n
    new = {k: v for k, v in long.items() if k not in LONG_FUNCTIONS}
    assert not new, f"functions over {MAX_LINES} lines, not on the list: {new}"
    gone = [k for k in LONG_FUNCTIONS if k not in long]
    assert not gone, f"listed but no longer long (take them off the list): {gone}"


# -- the text names only what exists -----------------------------------------------------
_TREE = "|".join(re.escape(t) for t in TREES + (".ci",))
_PATH = re.compile(rf"(?<![\w/.-])((?:{_TREE})/[\w/.-]*\w)(?![\w*<{{])")
_MODULE = re.compile(rf"(?<![\w./-])((?:{'|'.join(PACKAGES)})(?:\.\w+)+)")
EXEMPT_PATHS = ("out/", "creds/")


def _texts():
    yield "README.md", (ROOT / "README.md").read_text()
    for f in _py_files():
        yield f.relative_to(ROOT).as_posix(), f.read_text()


def _defines(src: str, name: str) -> bool:
    return (
        re.search(
            rf"^\s*(?:def|class)\s+{name}\b|^\s*(?:self\.)?{name}\s*[:=]"
            rf"|^\s*(?:from\s+\S+\s+)?import\s.*\b{name}\b",
            src,
            re.M,
        )
        is not None
    )


def _module_exists(dotted: str) -> bool:
    """A dotted name resolves: its longest module prefix is a file of ours, and the next
    part, if any, is a submodule or a name that module defines."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        base = ROOT.joinpath(*parts[:i])
        src = next(
            (p for p in (base.with_suffix(".py"), base / "__init__.py") if p.is_file()), None
        )
        if src is None:
            continue
        if i == len(parts):
            return True
        nxt = parts[i]
        return (
            (base / nxt).exists() or (base / f"{nxt}.py").exists() or _defines(src.read_text(), nxt)
        )
    return False


def test_every_path_and_module_named_in_the_text_exists():
    missing = []
    for where, text in _texts():
        for m in _PATH.finditer(text):
            p = m.group(1)
            if p.startswith(EXEMPT_PATHS) or "/out/" in p:
                continue
            if not (ROOT / p).exists():
                missing.append(f"{where}: {p}")
        for m in _MODULE.finditer(text):
            if not _module_exists(m.group(1)):
                missing.append(f"{where}: {m.group(1)}")
    assert not missing, "named but not there:\n" + "\n".join(sorted(set(missing)))


@pytest.mark.parametrize(
    "pattern,why",
    [
        (r"\bissues? ?#?\d+|\(#\d+\)", "issue numbers belong in commit messages"),
        (r"\b(?:session|stop) \d+\b", "a session's history belongs in commit messages"),
    ],
)
def test_the_code_says_what_is_not_its_history(pattern, why):
    hits = []
    rx = re.compile(pattern, re.I)
    for f in _py_files():
        rel = f.relative_to(ROOT).as_posix()
        if rel == "tests/unit/test_architecture.py":
            continue
        for i, line in enumerate(f.read_text().splitlines(), 1):
            if rx.search(line) and "noqa" not in line:
                hits.append(f"{rel}:{i}: {line.strip()[:100]}")
    assert not hits, why + ":\n" + "\n".join(hits)


def test_every_package_says_what_it_holds():
    for pkg in PACKAGES:
        for init in (ROOT / pkg).rglob("__init__.py"):
            doc = ast.get_docstring(ast.parse(init.read_text()))
            assert doc and len(doc) > 20, f"{init.relative_to(ROOT)}: no docstring"


def test_the_contract_covers_every_installed_package():
    """.importlinter's root packages, and those `reentry.warm` byte-compiles (the
    PACKAGES this file checks), are exactly the packages pyproject installs."""
    import tomllib

    include = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"
    ]["find"]["include"]
    assert {p.rstrip("*") for p in include} == set(PACKAGES)
    roots = re.search(r"root_packages =\n((?:\s+\w+\n)+)", (ROOT / ".importlinter").read_text())
    assert set(roots.group(1).split()) == set(PACKAGES)
