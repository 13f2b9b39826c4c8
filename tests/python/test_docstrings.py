"""The docstrings are the header comments: every entry of python/docstrings.spec is a verbatim comment of
its header, directly above (or trailing) its declaration, and appears in the docstrings of the module;
a declaration that goes missing fails the extraction (and so the build)."""

import inspect
import subprocess
import sys

import pytest

import cranelab
from cranelab import _cranelab
from conftest import BUILD_DIR, SOURCE_DIR

SCRIPT = SOURCE_DIR / "scripts" / "extract_docstrings.py"
SPEC = SOURCE_DIR / "python" / "docstrings.spec"
INCLUDE = SOURCE_DIR / "include" / "cranelab"


def comment_lines(text):
    return ["//" + (" " + line if line else "") for line in text.split("\n")]


def check_verbatim(header_lines, declaration, text):
    """text is the leading comment block, or a '//' block right above a line starting with the
    declaration, possibly followed by that line's trailing comment."""
    stripped = [line.strip() for line in header_lines]
    wanted = comment_lines(text)
    if declaration == "@file":
        return stripped[:len(wanted)] == wanted
    pattern = declaration.split(" >> ", 1)[-1].strip()
    for i, line in enumerate(stripped):
        code = line.split("//")[0].strip()
        if not code.startswith(pattern):
            continue
        trailing = line.split("//", 1)[1].strip() if "//" in line else ""
        block = wanted[:-1] if trailing and text.split("\n")[-1] == trailing else wanted
        if stripped[i - len(block):i] == block and (block or trailing):
            return True
    return False


def all_docstrings():
    docs = []
    for name in dir(_cranelab):
        obj = getattr(_cranelab, name)
        if obj.__doc__:
            docs.append(obj.__doc__)
        if inspect.isclass(obj):
            for member in vars(obj).values():
                doc = getattr(member, "__doc__", None)
                if doc:
                    docs.append(doc)
    return docs


def test_every_docstring_is_the_header_comment():
    entries = _cranelab._docstrings
    assert len(entries) > 100
    for key, header, declaration, text in entries:
        lines = (INCLUDE / header).read_text().splitlines()
        assert text.strip(), key
        assert check_verbatim(lines, declaration, text), f"{key}: not verbatim in {header}:\n{text}"


def test_every_extracted_comment_is_used():
    docs = all_docstrings()
    for key, _, _, text in _cranelab._docstrings:
        assert any(text in d for d in docs), f"{key} is extracted but no docstring shows it"


def test_examples_of_docstrings():
    assert "M(q), symmetric positive definite." in cranelab.CraneModel.mass_matrix.__doc__
    assert "Returns a (dof, dof) array." in cranelab.CraneModel.mass_matrix.__doc__  # the binding's note
    assert ("Builds the plant, the initial state and the controller, and runs the scenario."
            in cranelab.simulate.__doc__)
    assert cranelab.Controller.evaluate.__doc__.count("The law at (t, q, qdot, z)") == 1
    assert cranelab.CraneModel.__doc__.startswith("The 2 DOF tower crane with a flexible, length-varying hoist")
    assert "trolley mass (m1) [kg]; allowed (0, inf)" in cranelab.CraneParams.trolley_mass.__doc__
    assert "thesis (4.21)" not in cranelab.scenario.__doc__  # Python-side, not from a header


def run_script(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def test_build_header_is_current(tmp_path):
    out = tmp_path / "docstrings.h"
    assert run_script("--spec", SPEC, "--include-dir", INCLUDE, "--output", out).returncode == 0
    built = BUILD_DIR / "python" / "generated" / "cranelab_python" / "docstrings.h"
    assert out.read_text() == built.read_text(), "rebuild: the headers changed since the module was built"


@pytest.mark.parametrize("declaration,message", [
    ("void no_such_function(", "declaration 'void no_such_function(' not found"),
    ("double value", "matches lines 3, 6; make it unique"),
    ("int undocumented", "has no comment"),
    ("struct Missing >> double value", "scope 'struct Missing' matches 0 lines"),
])
def test_extraction_fails_loudly(tmp_path, declaration, message):
    (tmp_path / "include").mkdir()
    (tmp_path / "include" / "x.h").write_text(
        "// File comment.\n#pragma once\ndouble value;  // first\nstruct A {\n  // second\n  double value;\n"
        "\n  int undocumented;\n};\n")
    spec = tmp_path / "spec"
    spec.write_text(f"ok | x.h | struct A >> double value\nbad | x.h | {declaration}\n")
    out = tmp_path / "out.h"
    out.write_text("stale")
    proc = run_script("--spec", spec, "--include-dir", tmp_path / "include", "--output", out)
    assert proc.returncode == 1
    assert message in proc.stderr and "bad" in proc.stderr
    assert not out.exists(), "a failed extraction must not leave a header behind"
    spec.write_text("ok | x.h | struct A >> double value\nfile | x.h | @file\n")
    assert run_script("--spec", spec, "--include-dir", tmp_path / "include", "--print", "ok").stdout == "second\n"
