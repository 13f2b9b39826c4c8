"""The Python example of the README runs, and is tests/python/readme_example.py verbatim (the README's
```python block under the heading "## Python")."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import SOURCE_DIR

README = SOURCE_DIR / "README.md"
EXAMPLE = Path(__file__).with_name("readme_example.py")


def readme_block():
    """The first ```python block between '## Python' and the next '## ' heading, or None."""
    section = re.search(r"^## Python[ \t]*\n(.*?)(?=^## |\Z)", README.read_text(), re.M | re.S)
    if section is None:
        return None
    block = re.search(r"^```python[ \t]*\n(.*?)^```[ \t]*$", section.group(1), re.M | re.S)
    return None if block is None else block.group(1)


def run_example(code, tmp_path):
    # From the source tree (the example's scenario path is relative to it); the example writes into
    # out/, so run it in a copy of the layout it needs: scenarios/ linked, out/ in tmp_path.
    (tmp_path / "scenarios").symlink_to(SOURCE_DIR / "scenarios")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=dict(os.environ),
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("finished (2001,) (2001, 3)"), proc.stdout
    assert (tmp_path / "out" / "python_example" / "summary.json").is_file()


def test_example_runs(tmp_path):
    run_example(EXAMPLE.read_text(), tmp_path)


def test_readme_has_the_example(tmp_path):
    block = readme_block()
    if block is None:
        pytest.fail(f"{README} has no ```python block under a '## Python' heading; paste {EXAMPLE} there")
    assert block == EXAMPLE.read_text(), f"the README's Python example differs from {EXAMPLE}"
    run_example(block, tmp_path)
