"""The Python documentation against the module: every name README.md and docs/*.md give as
``ss.NAME`` or ``sphereshape.NAME`` exists, every function of docs/python.md's table exists with
the parameters it lists (in order, with the defaults it gives), every public name of the package
and of ``sphereshape.distributed`` is documented, and every ``python`` code block of README.md
and docs/python.md runs as written, in a folder where the files the blocks read are small meshes
of ../shared/data under the blocks' names (``FILES``). Seconds on 2 cores."""

import ast
import inspect
import os
import pathlib
import re

import pytest

import sphereshape as ss

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PYTHON_DOC = ROOT / "docs" / "python.md"

# The files the code blocks read, by the name they use, and the shared mesh standing in for each
# (small ones, so that the blocks run in seconds; any connectivity, as the blocks assume).
FILES = {
    "bunny.obj": "fixtures/bunny_low.obj",
    "a.obj": "fixtures/spot_low.obj",
    "b.obj": "fixtures/blub_low.obj",
    "c.obj": "fixtures/hand_lowres_closed.obj",
    "horse_ref.obj": "family/spot_arap/spot-arap-00-reference.obj",
    "horse-01.obj": "family/spot_arap/spot-arap-01-head-left.obj",
    "horse-02.obj": "family/spot_arap/spot-arap-02-head-right.obj",
}

# ``ss.NAME`` / ``sphereshape.NAME.NAME`` in prose and code (not part of a longer word or path).
DOTTED = re.compile(r"(?<![\w/.])(?:ss|sphereshape)\.([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)")


def resolve(path):
    """The object ``sphereshape.<path>`` (dotted), or an AttributeError naming what is missing."""
    obj = ss
    for i, part in enumerate(path.split(".")):
        if not hasattr(obj, part):
            raise AttributeError(f"sphereshape.{'.'.join(path.split('.')[:i + 1])} does not exist")
        obj = getattr(obj, part)
    return obj


def python_blocks(path):
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


def table_functions():
    """``(name, [(param, default text or None), ...])`` for every ``name(params)`` of the first
    column of docs/python.md's table under "## Functions"."""
    section = PYTHON_DOC.read_text().split("\n## Functions\n", 1)[1].split("\n## ", 1)[0]
    out = []
    for line in section.splitlines():
        if not line.startswith("| `"):
            continue
        first = re.split(r"(?<!\\)\|", line)[1]
        for name, params in re.findall(r"`([\w.]+)\(([^`]*)\)`", first):
            out.append((name, split_params(params)))
    return out


def split_params(text):
    """``a, b=1, c=(1, 2), **kw`` → ``[("a", None), ("b", "1"), ("c", "(1, 2)"), ("kw", None)]``."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += {"(": 1, "[": 1, ")": -1, "]": -1}.get(ch, 0)
        cur += ch
    if cur.strip():
        parts.append(cur)
    out = []
    for p in (p.strip() for p in parts):
        name, _, default = p.partition("=")
        out.append((name.strip().lstrip("*"), default.strip() or None))
    return out


def test_every_dotted_name_in_the_docs_exists():
    missing = []
    for doc in DOCS:
        for lineno, line in enumerate(doc.read_text().splitlines(), 1):
            for path in DOTTED.findall(line):
                try:
                    resolve(path)
                except AttributeError as e:
                    missing.append(f"{doc.relative_to(ROOT)}:{lineno}: {e}")
    assert not missing, "\n".join(missing)


def test_the_function_table_matches_the_signatures():
    problems = []
    rows = table_functions()
    assert len(rows) > 20, rows
    for name, params in rows:
        try:
            fn = resolve(name)
        except AttributeError as e:
            problems.append(str(e))
            continue
        sig = inspect.signature(fn).parameters
        if [p for p, _ in params] != list(sig):
            problems.append(f"{name}: docs/python.md lists {[p for p, _ in params]}, the function has {list(sig)}")
            continue
        for p, default in params:
            if default is None or default == "...":
                continue
            real = sig[p].default
            if type(real).__name__ == "_Unset":  # the library's default, given in the docstring
                continue
            try:
                documented = ast.literal_eval(default)
            except ValueError:
                problems.append(f"{name}: the default {p}={default} is not a literal")
                continue
            if documented != real:
                problems.append(f"{name}: docs/python.md gives {p}={default}, the function has {real!r}")
    assert not problems, "\n".join(problems)


def test_every_public_name_is_documented():
    text = PYTHON_DOC.read_text()
    undocumented = [n for n in ss.__all__ if f"`{n}" not in text and f"{n}(" not in text]
    assert not undocumented, f"in sphereshape.__all__ but not in docs/python.md: {undocumented}"
    both = text + (ROOT / "docs" / "distributed.md").read_text()
    undocumented = [n for n in ss.distributed.__all__ if not re.search(rf"`(\w+\.)*{n}\b", both)]
    assert not undocumented, f"in sphereshape.distributed.__all__ but not documented: {undocumented}"


@pytest.fixture
def doc_files(data, tmp_path, monkeypatch):
    """A working folder holding the blocks' input files (links to the shared meshes)."""
    for name, shared in FILES.items():
        os.symlink(data / shared, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("doc", ["README.md", "docs/python.md"])
def test_every_python_block_runs(doc, doc_files):
    blocks = python_blocks(ROOT / doc)
    assert blocks, f"{doc} has no python block"
    namespace = {"__name__": "__doc_blocks__"}
    for i, block in enumerate(blocks):
        code = compile(block, f"{doc} python block {i + 1}", "exec")
        exec(code, namespace)  # the blocks of one file share their names, as a reader runs them
    # What the blocks say they produce.
    assert (doc_files / "bunny.png").is_file()
    n_k5 = 10 * 4**5 + 2
    assert [m["points"].shape for m in namespace["members"]] == [(n_k5, 3)] * 3
    assert namespace["D"].shape == (3, 3)
