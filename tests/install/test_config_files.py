"""Named configurations (``--config NAME``, ``sea-hil config list``) and optional matplotlib.

Plots without matplotlib: a subprocess with ``sys.modules["matplotlib"] = None`` (an import
of it then fails as when it is not installed) runs the demo and ``report --plot``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sea_hil.cli import main
from sea_hil.config_files import config_dir, find_config, named_configs
from sea_hil.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]
NO_MATPLOTLIB = "import sys; sys.modules['matplotlib'] = None; from sea_hil.cli import main; "
MISSING = "plots need matplotlib: pip install 'sea-hil[plots]'"


def test_names_map_to_the_files_of_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert config_dir() == REPO / "config"  # a source checkout reads its own folder
    configs = named_configs()
    assert configs["paper"] == REPO / "config" / "sea-paper.yaml"
    assert configs["controllers/l1rrc-T5ms"] == REPO / "config/controllers/l1rrc-T5ms.yaml"
    assert len(configs) == len(list((REPO / "config").rglob("*.yaml")))
    for alias in ("sea-paper", "sea-paper.yaml", "paper.yaml"):
        assert find_config(alias) == configs["paper"]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").write_text("plant:\n  load_kg: 2.0\n", encoding="utf-8")
    assert find_config("paper") == Path("paper")  # an existing path wins over a name
    with pytest.raises(ConfigError, match="sea-hil config list"):
        find_config("no-such-config")


def test_cli_names(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == list(named_configs())
    assert any(line.startswith("paper ") and "Table 1" in line for line in out)
    assert main(["config", "check", "paper", "scenarios/wall"]) == 0
    assert "position_deg: 45.0" in capsys.readouterr().out
    assert main(["sim", "--config", "nope", "--json"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope: no such file" in err and "config list" in err


def no_matplotlib(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-c", NO_MATPLOTLIB + code], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_demo_and_report_without_matplotlib(tmp_path: Path) -> None:
    (tmp_path / "short.yaml").write_text("scenario:\n  duration_s: 0.4\n", encoding="utf-8")
    p = no_matplotlib("sys.exit(main(['demo', '--config', 'short.yaml', '--out', 'd.mcap']))",
                      tmp_path)
    assert p.returncode == 0, p.stderr
    assert "l1rrc-gc      2.25" in p.stdout  # the table's last row
    assert f"sea-hil: no figure: {MISSING}\n" in p.stderr and "Traceback" not in p.stderr
    assert (tmp_path / "d-report.md").is_file() and not (tmp_path / "d-report.png").exists()
    p = no_matplotlib("sys.exit(main(['report', 'd-rrc-1.5kg.mcap', '--plot', 'x.png']))",
                      tmp_path)
    assert p.returncode == 2 and p.stderr == f"sea-hil: error: {MISSING}\n"
