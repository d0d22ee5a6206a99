"""Object dictionaries from EDS/DCF files, parsed once per file and node id (read-only)."""

from __future__ import annotations

import configparser
from functools import cache
from pathlib import Path

from canopen.objectdictionary import ObjectDictionary, ObjectDictionaryError, import_od

from drivers.errors import EdsError


@cache
def _load(path: Path, node_id: int) -> ObjectDictionary:
    try:
        return import_od(str(path), node_id)
    except (OSError, configparser.Error, ObjectDictionaryError, ValueError, KeyError) as exc:
        raise EdsError(f"{path}: cannot read the EDS/DCF: {exc}") from exc


def load_eds(path: str | Path, node_id: int) -> ObjectDictionary:
    """The dictionary of ``path`` (EDS or DCF) with ``$NODEID`` = ``node_id``.

    Raises ``EdsError`` (naming the file) if it cannot be read or parsed.
    """
    if not Path(path).is_file():
        raise EdsError(f"{path}: no such EDS/DCF file")
    return _load(Path(path).resolve(), node_id)
