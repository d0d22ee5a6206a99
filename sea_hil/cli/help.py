"""``--help`` that shows every default: the flag's own, or the configuration key it overrides
with that key's built-in value (a ``--config`` file may change it)."""

from __future__ import annotations

import argparse
from typing import Any

from sea_hil.cli.common import OVERRIDES
from sea_hil.config import Config, to_dict

#: Unit of a configuration value, by the end of its key.
UNITS = (("_deg", "°"), ("_permille", " ‰"), ("_nm_per_rad", " N·m/rad"), ("_kg", " kg"),
         ("_dps", "°/s"), ("_hz", " Hz"), ("_ms", " ms"), ("_s", " s"))  # fmt: skip


def config_value(key: str, cfg: Config | None = None) -> str:
    """The value of a dotted configuration ``key`` with its unit, e.g. ``90°``."""
    node: Any = to_dict(cfg or Config())
    for part in key.split("."):
        node = node[part]
    if node is None or node == "":
        return "none"
    text = f"{node:g}" if isinstance(node, float) else str(node)
    unit = next((u for end, u in UNITS if key.endswith(end)), "")
    return text + unit


def config_default(key: str) -> str:
    """``key = value`` as the help shows a default taken from the configuration."""
    return f"{key} = {config_value(key)}"


class DefaultsFormatter(argparse.HelpFormatter):
    """Appends ``(default: …)`` to every option's help that does not state its default."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.default is argparse.SUPPRESS or "default" in text or not action.option_strings:
            return action.help
        key = OVERRIDES.get(action.dest)
        if key is not None:
            return f"{text} (default: {config_default(key).replace('%', '%%')})"
        if action.default is None or isinstance(action.default, bool) or action.default == []:
            return action.help
        return f"{text} (default: %(default)s)"


class HelpParser(argparse.ArgumentParser):
    """An ArgumentParser whose help shows defaults (its subcommands' parsers too)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)


def run_defaults_text() -> str:
    """What ``run`` does unless told otherwise, from the built-in configuration."""
    keys = ("scenario.trajectory", "scenario.start_deg", "scenario.target_deg",
            "scenario.step_time_s", "scenario.duration_s", "safety.current_limit_permille",
            "safety.link_min_deg", "safety.link_max_deg", "controller.kind",
            "controller.period_s", "can.drive_node", "can.encoder_node")  # fmt: skip
    return ("Defaults from the configuration (change them with --config FILE or the flags): "
            + ", ".join(config_default(k) for k in keys)
            + "; angles are absolute link angles, the current limit is written to the "
            "drive's 0x6073.")  # fmt: skip
