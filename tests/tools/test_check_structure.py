"""tools/check_structure.py: every rule fires on a tiny synthetic tree, and a clean tree passes.

Each test writes a few modules below ``tmp_path`` (a stand-in for the repository root) and
runs the checker's ``main`` on it, so no rule can silently stop checking.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "tools" / "check_structure.py"


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("check_structure", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while being built
    spec.loader.exec_module(module)
    return module


cs = _load()

CLEAN: dict[str, str] = {
    "sea_hil/__init__.py": "",
    "sea_hil/errors.py": "class SeaHilError(Exception):\n    pass\n",
    "sea_hil/model/__init__.py": "",
    "sea_hil/model/sea.py": "import math\n\nfrom sea_hil.errors import SeaHilError\n",
    "sea_hil/control/rrc.py": "from sea_hil.model import sea\n",
    "sea_hil/runtime/__init__.py": "",
    "sea_hil/runtime/node.py": "import time\n\nimport can\n\nfrom sea_hil.control import rrc\n",
    "sea_hil/report/__init__.py": "",
    "sea_hil/report/summary.py": "from pathlib import Path\n\nfrom sea_hil.model.sea import math\n",
    "drivers/__init__.py": "",
    "drivers/cia301/__init__.py": "",
    "drivers/cia301/scale.py": "INCREMENTS = 4096\n",
    "drivers/cia301/bus.py": "import can\n\nfrom . import scale\n",
}


def write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


def run(root: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    code = cs.main(["--root", str(root)])
    return code, capsys.readouterr().out.splitlines()


def violations(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], changes: dict[str, str]
) -> list[str]:
    """The violation lines (summary dropped) for the clean tree with ``changes`` applied."""
    code, lines = run(write(tmp_path, {**CLEAN, **changes}), capsys)
    assert code == 1, lines
    assert lines[-1].startswith("check_structure: ")
    return [line for line in lines[:-1] if not line.startswith("    ")]  # details dropped


def test_clean_tree_passes_with_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, lines = run(write(tmp_path, CLEAN), capsys)
    assert code == 0, lines
    assert lines == [
        f"check_structure: ok; {len(CLEAN)} modules, 5 import edges; "
        "largest module sea_hil/runtime/node.py (5 lines); no functions"
    ]


def test_circle_through_function_level_and_type_checking_imports(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    found = violations(
        tmp_path,
        capsys,
        {
            "sea_hil/config.py": "def load():\n    from sea_hil import build\n",
            "sea_hil/build.py": (
                "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n"
                "    from sea_hil.config import load\n"
            ),
        },
    )
    assert len(found) == 1, found
    assert found[0].startswith("sea_hil/build.py:4: circle: import circle of 2 modules")
    assert "sea_hil.build (sea_hil/build.py:4) → sea_hil.config (sea_hil/config.py:2)" in found[0]
    _, lines = run(tmp_path, capsys)
    assert lines[1:4] == [
        "    edges inside the circle (cut one per loop):",
        "    sea_hil.build → sea_hil.config (sea_hil/build.py:4)",
        "    sea_hil.config → sea_hil.build (sea_hil/config.py:2)",
    ]


def test_relative_import_circle_and_self_import(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    found = violations(
        tmp_path,
        capsys,
        {
            "drivers/cia301/scale.py": "from .bus import can\n",
            "sea_hil/errors.py": "import sea_hil.errors\n",
        },
    )
    assert [v.split(": ")[1] for v in found] == ["circle", "circle"], found
    assert "[drivers.cia301.bus, drivers.cia301.scale]" in found[0]
    assert found[1].startswith("sea_hil/errors.py:1: circle: import circle of 1 modules")


def test_from_package_import_submodule_is_not_an_edge_to_the_package(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # model/__init__ imports sea; sea imports a submodule of model by `from model import x`:
    # no circle, since that edge goes to the submodule only.
    tree = {
        **CLEAN,
        "sea_hil/model/__init__.py": "from sea_hil.model.sea import math\n",
        "sea_hil/model/sea.py": "from sea_hil.model import params\n",
        "sea_hil/model/params.py": "G = 9.81\n",
    }
    code, lines = run(write(tmp_path, tree), capsys)
    assert code == 0, lines


def test_from_package_import_name_is_an_edge_to_the_package_init(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    found = violations(
        tmp_path,
        capsys,
        {
            "sea_hil/model/__init__.py": "from sea_hil.model.sea import math\n",
            "sea_hil/model/sea.py": "from sea_hil.model import G\n",
        },
    )
    assert len(found) == 1 and ": circle: " in found[0], found
    assert "[sea_hil.model, sea_hil.model.sea]" in found[0]


def test_drivers_importing_sea_hil(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    found = violations(
        tmp_path,
        capsys,
        {
            "drivers/cia301/scale.py": (
                "def f():\n    from sea_hil.errors import SeaHilError\n    import sea_hil\n"
            )
        },
    )
    assert found == [
        "drivers/cia301/scale.py:2: drivers-standalone: drivers/ must not import sea_hil "
        "(sea_hil.errors)",
        "drivers/cia301/scale.py:3: drivers-standalone: drivers/ must not import sea_hil (sea_hil)",
    ]


@pytest.mark.parametrize(
    ("path", "source", "target"),
    [
        ("sea_hil/report/summary.py", "from sea_hil.runtime import node\n", "sea_hil.runtime.node"),
        ("sea_hil/report/summary.py", "from ..runtime.node import can\n", "sea_hil.runtime.node"),
        ("sea_hil/runtime/node.py", "import sea_hil.report.summary\n", "sea_hil.report.summary"),
        ("sea_hil/runtime/node.py", "from sea_hil import report\n", "sea_hil.report"),
    ],
)
def test_report_and_runtime_do_not_import_each_other(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], path: str, source: str, target: str
) -> None:
    found = violations(tmp_path, capsys, {path: source})
    assert len(found) == 1, found
    assert found[0].startswith(f"{path}:1: report-runtime: ")
    assert found[0].endswith(f"({target})")


@pytest.mark.parametrize(
    ("module", "what"),
    [
        ("can", "CAN (python-can)"),
        ("canopen", "CAN (canopen)"),
        ("socket", "sockets"),
        ("asyncio", "sockets"),
        ("selectors", "sockets"),
        ("os.path", "files"),
        ("io", "files"),
        ("pathlib", "files"),
        ("shutil", "files"),
        ("tempfile", "files"),
        ("time", "clocks"),
        ("datetime", "clocks"),
    ],
)
@pytest.mark.parametrize("package", ["model", "control", "safety"])
def test_pure_layers_import_no_io_or_clocks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], module: str, what: str, package: str
) -> None:
    path = f"sea_hil/{package}/leaf.py"
    found = violations(tmp_path, capsys, {path: f"import math\nfrom {module} import x\n"})
    assert found == [f"{path}:2: pure: pure layer imports {module} ({what})"]


def test_pure_layers_call_no_open(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = "import builtins\n\n\ndef f():\n    open('x')\n    builtins.open('y')\n"
    found = violations(tmp_path, capsys, {"sea_hil/safety/guard.py": source})
    assert found == [
        "sea_hil/safety/guard.py:5: pure: pure layer calls open() (files)",
        "sea_hil/safety/guard.py:6: pure: pure layer calls open() (files)",
    ]


def test_pure_layers_do_not_pull_io_in_through_the_tree(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # scale.py itself is clean, but importing it runs drivers/cia301/__init__.py, which
    # imports python-can: the model may only import a scale module that stays clean.
    found = violations(
        tmp_path,
        capsys,
        {
            "drivers/cia301/__init__.py": "from drivers.cia301 import bus\n",
            "sea_hil/model/encoder.py": "from drivers.cia301.scale import INCREMENTS\n",
        },
    )
    assert len(found) == 1, found
    assert found[0].startswith(
        "sea_hil/model/encoder.py:1: pure: pure layer imports drivers.cia301, which pulls in can "
        "(CAN (python-can)): drivers.cia301 → drivers.cia301.bus (drivers/cia301/bus.py:1)"
    )


def test_module_over_500_lines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    found = violations(tmp_path, capsys, {"sea_hil/big.py": "x = 1\n" * 501})
    assert found == ["sea_hil/big.py:1: module-size: 501 lines (at most 500)"]
    code, _ = run(write(tmp_path, {"sea_hil/big.py": "x = 1\n" * 500}), capsys)
    assert code == 0


def _function(name: str, lines: int, indent: str = "") -> str:
    body = "".join(f"{indent}    x{i} = {i}\n" for i in range(lines - 1))
    return f"{indent}def {name}():\n{body}"


def test_function_over_80_lines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = (
        _function("short", 80)
        + "\n\nclass Node:\n"
        + _function("run", 81, "    ")
        + "\n\nasync def outer():\n"
        + _function("inner", 81, "    ")
    )
    found = violations(tmp_path, capsys, {"sea_hil/runtime/node.py": source})
    assert found == [
        "sea_hil/runtime/node.py:84: function-size: Node.run is 81 lines (at most 80)",
        "sea_hil/runtime/node.py:167: function-size: outer is 82 lines (at most 80)",
        "sea_hil/runtime/node.py:168: function-size: outer.<locals>.inner is 81 lines (at most 80)",
    ]


def test_the_integrator_is_the_one_named_exception(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    long_step = "class SeaModel:\n" + _function("step", 120, "    ")
    code, lines = run(write(tmp_path, {**CLEAN, "sea_hil/model/sea.py": long_step}), capsys)
    assert code == 0, lines
    assert list(cs.LONG_FUNCTIONS) == [("sea_hil/model/sea.py", "SeaModel.step")]
    assert all(reason for reason in cs.LONG_FUNCTIONS.values())
    # the same function elsewhere is not excused
    found = violations(tmp_path, capsys, {"sea_hil/model/other.py": long_step})
    assert found == [
        "sea_hil/model/other.py:2: function-size: SeaModel.step is 120 lines (at most 80)"
    ]


def test_import_of_a_missing_in_tree_module(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    found = violations(tmp_path, capsys, {"sea_hil/errors.py": "from sea_hil.nope import x\n"})
    assert found == ["sea_hil/errors.py:1: missing: imports sea_hil.nope, not in the tree"]


def test_script_exit_codes(tmp_path: Path) -> None:
    write(tmp_path, {**CLEAN, "drivers/cia301/scale.py": "import sea_hil\n"})
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--root", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    assert "drivers-standalone" in done.stdout
    empty = tmp_path / "empty"
    empty.mkdir()
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--root", str(empty)],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert done.returncode == 2
    assert "neither of sea_hil, drivers" in done.stderr
