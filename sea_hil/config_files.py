"""The named configuration files: the repository's ``config/`` folder, shipped in the wheel.

A name is a file's path under ``config/`` without ``.yaml`` (``controllers/l1rrc-T5ms``,
``scenarios/wall``); a top-level ``sea-NAME.yaml`` is named ``NAME`` (``paper`` is
``config/sea-paper.yaml``). ``find_config`` turns a ``--config`` argument into a file: an
existing path wins over a name. The folder is the source checkout's ``config/`` when sea-hil
runs from one (``PYTHONPATH`` or an editable install), else the installed package data
``sea_hil.configs`` (setup.py maps it onto ``config/``).

Raises ``ConfigError`` (CLI exit 2) for an argument that is neither a file nor a name.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

from sea_hil.errors import ConfigError

PACKAGE_DIR = "configs"  # config/ is installed as the package data sea_hil/configs/
SUFFIX = ".yaml"
TOP_PREFIX = "sea-"  # config/sea-paper.yaml is named "paper"
SENTENCE_END = re.compile(r"(?<=\.)\s+(?=[A-Z])")


def config_dir() -> Path:
    """The folder of the named configurations (a source checkout's, else the installed one)."""
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / "config").is_dir():
        return checkout / "config"
    root = resources.files("sea_hil") / PACKAGE_DIR  # the wheel's sea_hil/configs/
    if not isinstance(root, Path) or not root.is_dir():  # a zipped install has no paths
        raise ConfigError(f"the named configurations are not installed ({root}); pass a YAML "
                          "file to --config")
    return root


def name_of(rel: Path) -> str:
    """The name of the file ``rel`` (relative to the folder): ``sea-paper.yaml`` → ``paper``."""
    stem = rel.with_suffix("").as_posix()
    if len(rel.parts) == 1 and stem.startswith(TOP_PREFIX):
        return stem[len(TOP_PREFIX):]
    return stem


def named_configs() -> dict[str, Path]:
    """Every named configuration, name → file, sorted by name."""
    root = config_dir()
    files = (p for p in root.rglob(f"*{SUFFIX}") if p.is_file())
    return dict(sorted((name_of(p.relative_to(root)), p) for p in files))


def description(path: Path) -> str:
    """A file's one-line description: the first sentence of its leading comment."""
    words: list[str] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        words.append(line.lstrip("#").strip())
    return SENTENCE_END.split(" ".join(words), maxsplit=1)[0]


def listing() -> str:
    """``sea-hil config list``: one line per name, with its description."""
    configs = named_configs()
    width = max((len(n) for n in configs), default=0)
    return "\n".join(f"{name:<{width}}  {description(p)}" for name, p in configs.items())


def find_config(arg: str) -> Path:
    """The file a ``--config`` argument means: an existing path, else a named configuration
    (``paper``, ``controllers/l1rrc-T5ms``; also with ``.yaml`` or the ``sea-`` prefix)."""
    path = Path(arg)
    if path.exists():
        return path
    key = arg.removesuffix(SUFFIX)
    configs = named_configs()
    found = configs.get(key) or configs.get(name_of(Path(key + SUFFIX)))
    if found is None:
        raise ConfigError(f"{arg}: no such file and no configuration of that name "
                          f"(`sea-hil config list` shows the names)")
    return found
