"""`cmake --install <build> --component python` (docs/python.md), into a temporary DESTDIR: the package
lands in the configured site directory, which by default is on /usr/bin/python3's sys.path, and the
installed copy imports and runs on its own."""

import os
import subprocess
import sys
from pathlib import Path

from conftest import BUILD_DIR

# The absolute install directory CMake resolved (CMAKE_INSTALL_PREFIX / CRANELAB_PYTHON_INSTALL_DIR).
INSTALL_PATH = os.environ.get("CRANELAB_PYTHON_INSTALL_PATH")


def cache_value(name):
    for line in (BUILD_DIR / "CMakeCache.txt").read_text().splitlines():
        if line.startswith(name + ":"):
            return line.split("=", 1)[1]
    return None


def install_path():
    if INSTALL_PATH:
        return INSTALL_PATH
    rel = cache_value("CRANELAB_PYTHON_INSTALL_DIR")
    return rel if os.path.isabs(rel) else os.path.join(cache_value("CMAKE_INSTALL_PREFIX"), rel)


def clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "CRANELAB_"))}
    env.update(extra)
    return env


def test_install_component_python(tmp_path):
    proc = subprocess.run(["cmake", "--install", str(BUILD_DIR), "--component", "python"],
                          env=clean_env(DESTDIR=str(tmp_path)), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    site = Path(str(tmp_path) + install_path())
    package = site / "cranelab"
    assert (package / "__init__.py").is_file()
    extensions = list(package.glob("_cranelab*.so"))
    assert len(extensions) == 1, list(package.iterdir())
    # Nothing but the package: the component installs no library, headers or CLI.
    installed = {p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file()}
    assert all(str(p).startswith(str(Path(install_path()).relative_to("/") / "cranelab")) for p in installed), installed

    code = ("import cranelab, sys; "
            "s = cranelab.scenario(plant={'modes': 0}, initial={'phi': 10.0}, "
            "input={'tau': {'type': 'holding'}}, simulation={'duration': 0.5}); "
            "r = cranelab.simulate(s); print(cranelab.__file__); print(r.status, r.rows)")
    run = subprocess.run([sys.executable, "-c", code], env=clean_env(PYTHONPATH=str(site)), cwd=tmp_path,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    file_line, result_line = run.stdout.splitlines()
    assert file_line.startswith(str(package)), "imported the build tree, not the installed copy"
    assert result_line == "finished 51"


def test_default_install_dir_is_on_debian_sys_path():
    if cache_value("CRANELAB_PYTHON_INSTALL_DIR") != f"lib/python{sys.version_info.major}.{sys.version_info.minor}/dist-packages" \
            or cache_value("CMAKE_INSTALL_PREFIX") != "/usr/local":
        return  # configured elsewhere on purpose
    path = subprocess.run(["/usr/bin/python3", "-c", "import sys; print('\\n'.join(sys.path))"],
                          env=clean_env(), capture_output=True, text=True).stdout.split("\n")
    assert install_path() in path, f"{install_path()} is not on /usr/bin/python3's sys.path: {path}"
