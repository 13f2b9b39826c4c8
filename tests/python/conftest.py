"""Fixtures of the Python tests (docs/python.md). CTest runs them with PYTHONPATH=<build>/python and
CRANELAB_CLI, CRANELAB_BUILD_DIR, CRANELAB_SOURCE_DIR set (python/CMakeLists.txt); run by hand:

    PYTHONPATH=build/python /usr/bin/python3 -m pytest tests/python

(the CLI and the build directory are then found next to the imported package).
"""

import os
import re
import subprocess
from pathlib import Path

import pytest

import cranelab

SOURCE_DIR = Path(os.environ.get("CRANELAB_SOURCE_DIR", Path(__file__).resolve().parents[2]))
# <build>/python/cranelab/__init__.py -> <build>
BUILD_DIR = Path(os.environ.get("CRANELAB_BUILD_DIR", Path(cranelab.__file__).resolve().parents[2]))
CLI = Path(os.environ.get("CRANELAB_CLI", BUILD_DIR / "cranelab"))

# A closed-loop thesis run (rigid cable, CVODE), shortened: ~0.1 s of computing.
ASMC = SOURCE_DIR / "scenarios" / "thesis" / "asmc_qa_4_5.toml"


@pytest.fixture(scope="session")
def source_dir():
    return SOURCE_DIR


@pytest.fixture(scope="session")
def build_dir():
    return BUILD_DIR


@pytest.fixture(scope="session")
def cli():
    if not CLI.is_file():
        pytest.fail(f"the CLI {CLI} does not exist: build the target cranelab_cli or set CRANELAB_CLI")
    return CLI


def with_duration(toml_text: str, duration: float) -> str:
    """The scenario text with [simulation] duration replaced (the key must be there once)."""
    text, n = re.subn(r"(?m)^duration\s*=.*$", f"duration = {duration!r}", toml_text)
    assert n == 1, "expected one 'duration = ...' line"
    return text


@pytest.fixture
def short_asmc_file(tmp_path):
    """asmc_qa_4_5.toml with a 3 s duration, as a file (for the CLI and load_scenario)."""
    path = tmp_path / "asmc_short.toml"
    path.write_text(with_duration(ASMC.read_text(), 3.0))
    return path


def run_cli(cli_path, *args, check=True):
    proc = subprocess.run([str(cli_path), *map(str, args)], capture_output=True, text=True)
    if check and proc.returncode not in (0, 1):
        raise AssertionError(f"cranelab {' '.join(map(str, args))} failed ({proc.returncode}): {proc.stderr}")
    return proc
