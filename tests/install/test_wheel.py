"""The wheel as a pip user gets it: built offline, installed (not editable) into a fresh venv,
run from an unrelated directory, with the named configurations shipped inside it.

The build uses this venv's setuptools (``--no-build-isolation``, no network; the dev extra
pins setuptools >= 77); the fresh venv sees this venv's packages (a ``.pth`` file: what
``--system-site-packages`` does for the base interpreter) and the wheel goes in with
``--no-deps --no-index``. ``PYTHONPATH`` is dropped so nothing is
imported from the source tree.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import venv
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest

from sea_hil import __version__
from sea_hil.config_files import name_of

REPO = Path(__file__).resolve().parents[2]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "LICENSE", "sea_hil", "drivers", "config")
METRICS = ("static_error_deg", "overshoot_pct", "t50_s", "peak_current_permille", "faults")
DEMO_ROWS = [(c, f"{m:.2f}") for c in ("rrc", "l1rrc", "l1rrc-gc") for m in (0.75, 1.5, 2.25)]


def run(cmd: list[str], cwd: Path, env: dict[str, str]) -> str:
    """Run ``cmd``; its stdout (the test fails with stderr on a non-zero exit)."""
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"{cmd} exit {p.returncode}:\n{p.stdout}\n{p.stderr}"
    return p.stdout


def build_wheel(tmp: Path, env: dict[str, str]) -> Path:
    """``pip wheel`` of a copy of the sources (the build leaves build/ in the tree it builds)."""
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        item = REPO / name
        if item.is_dir():
            shutil.copytree(item, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(item, src / name)
    out = tmp / "dist"
    run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "--no-index", "--disable-pip-version-check", "-w", str(out), str(src)], tmp, env)
    (wheel,) = out.glob("sea_hil-*.whl")
    with zipfile.ZipFile(wheel) as z:
        shipped = set(z.namelist())
    code = [p.relative_to(REPO).as_posix() for d in ("sea_hil", "drivers")
            for p in (REPO / d).rglob("*.py") if "__pycache__" not in p.parts]
    assert not [c for c in code if c not in shipped], "modules missing from the wheel"
    configs = [f"sea_hil/configs/{p.relative_to(REPO / 'config').as_posix()}"
               for p in (REPO / "config").rglob("*.yaml")]
    assert configs and not [c for c in configs if c not in shipped]
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in shipped)
    return wheel


def install(wheel: Path, tmp: Path, env: dict[str, str]) -> Path:
    """A fresh venv with the wheel installed; returns its bin/ folder."""
    root = tmp / "venv"
    venv.create(root, with_pip=False)
    py = root / "bin" / "python"
    purelib = run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                  tmp, env).strip()
    # this venv's packages after the fresh venv's own (a .pth line adds a folder to sys.path)
    Path(purelib, "test-venv.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
         "--no-index", "--ignore-installed", "--disable-pip-version-check", str(wheel)],
        tmp, env)
    return root / "bin"


@pytest.mark.timeout(240)
def test_the_installed_wheel_runs_from_anywhere(tmp_path: Path) -> None:
    setuptools = version("setuptools")
    assert int(setuptools.split(".")[0]) >= 77, f"setuptools {setuptools}: pip install -e '.[dev]'"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    wheel = build_wheel(tmp_path, env)
    bin_ = install(wheel, tmp_path, env)
    here = tmp_path / "elsewhere"
    here.mkdir()
    sea_hil = str(bin_ / "sea-hil")

    where = run([str(bin_ / "python"), "-c", "import sea_hil.config_files as c; "
                 "print(c.__file__); print(c.config_dir())"], here, env).split()
    assert all(p.startswith(str(tmp_path / "venv")) for p in where), where  # not the tree

    assert run([sea_hil, "--version"], here, env).strip() == f"sea-hil {__version__}"

    listed = run([sea_hil, "config", "list"], here, env).splitlines()
    names = [line.split()[0] for line in listed]
    root = REPO / "config"
    assert names == sorted(name_of(p.relative_to(root)) for p in root.rglob("*.yaml"))
    assert "paper" in names and "controllers/l1rrc-T5ms" in names
    assert all(len(line.split(maxsplit=1)) == 2 for line in listed)  # each has a description

    m = json.loads(run([sea_hil, "sim", "--config", "controllers/l1rrc-T5ms", "--json"],
                       here, env))
    assert set(METRICS) <= set(m) and m["faults"] == []
    assert abs(m["static_error_deg"]) < 0.05

    py_m = run([str(bin_ / "python"), "-m", "sea_hil", "--version"], here, env)
    assert py_m.strip() == f"sea-hil {__version__}"

    table = run([sea_hil, "demo", "--no-log"], here, env).splitlines()
    rows = [tuple(line.split()[:2]) for line in table if line.split()[:1] in (
        ["rrc"], ["l1rrc"], ["l1rrc-gc"])]
    assert rows == DEMO_ROWS
    assert not list(here.iterdir())  # --no-log: nothing written where it ran
