"""Which bus the CLI opens: python-can's conventions, key by key (flags, then a ``bus:``
section written in YAML, then python-can's configuration), no built-in bus, typed options,
CAN FD, and notes for settings python-can ignores."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from sea_hil.config import BusConfig, parse_config
from sea_hil.errors import ConfigError, UsageError
from sea_hil.runtime.bus import BusRequest, parse_option, resolve_bus

from .conftest import BusSpy, Emulator, run_cli

RUN = ("run", "--lockstep", "--no-log", "--duration", "0.05")


def write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("command", ["run", "emulate", "status", "estop"])
def test_no_bus_named_anywhere_exits_2(
    command: str, clean_env: Path, spy: BusSpy, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(capsys, command)
    assert code == 2, err
    line = err.strip()
    assert line.startswith("sea-hil: error: no CAN bus named") and "\n" not in line
    for way in ("--bus", "-i", "bus: section", "CAN_INTERFACE", "~/.canrc"):
        assert way in line
    assert spy.channels == []  # not even the old built-in virtual:sea


WAYS = {
    "flags -i/-c": ([], ["-i", "virtual", "-c", "{ch}"]),
    "--bus short form": ([], ["--bus", "virtual:{ch}"]),
    "CAN_INTERFACE/CAN_CHANNEL": (["CAN_INTERFACE=virtual", "CAN_CHANNEL={ch}"], []),
    "~/.canrc": (["canrc"], []),
    "bus: section in YAML": (["yaml"], []),
}


@pytest.mark.parametrize("way", list(WAYS))
def test_each_way_selects_the_bus_end_to_end(
    way: str, clean_env: Path, spy: BusSpy, emulator: Emulator,
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """The run completes against the emulator only if the bus opened is the one named."""
    env, flags = WAYS[way]
    ch = emulator.channel
    argv = [a.replace("{ch}", ch) for a in flags]
    for item in env:
        if item == "canrc":
            (clean_env / ".canrc").write_text(f"[default]\ninterface = virtual\nchannel = {ch}\n")
        elif item == "yaml":
            yaml = write(clean_env / "bus.yaml", f"bus:\n  interface: virtual\n  channel: {ch}\n")
            argv += ["--config", yaml]
        else:
            key, _, value = item.partition("=")
            monkeypatch.setenv(key, value.replace("{ch}", ch))
    code, out, err = run_cli(capsys, *RUN, *argv)
    assert code == 0, err
    assert spy.channels == [ch]
    assert f"on virtual:{ch}" in out


def test_precedence_flags_then_yaml_then_python_can(
    clean_env: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", "from-env")
    monkeypatch.setenv("CAN_BITRATE", "250000")
    (clean_env / ".canrc").write_text("[default]\ninterface = pcan\nchannel = from-canrc\n")
    nothing = BusConfig()
    env = resolve_bus(BusRequest(), nothing)  # the environment beats ~/.canrc, as in python-can
    assert (env.interface, env.channel, env.bitrate) == ("virtual", "from-env", 250000)
    assert "python-can" in env.origin("channel")
    yaml = parse_config("bus:\n  channel: from-yaml\n  bitrate: 500000\n").bus
    spec = resolve_bus(BusRequest(), yaml)  # key by key: channel and bitrate from the YAML
    assert (spec.interface, spec.channel, spec.bitrate) == ("virtual", "from-yaml", 500000)
    assert spec.origin("channel") == "bus.channel"
    spec = resolve_bus(BusRequest(channel="from-flag", bitrate=125000), yaml)
    assert (spec.channel, spec.bitrate) == ("from-flag", 125000)
    assert spec.origin("bitrate") == "-b/--bitrate"
    spec = resolve_bus(BusRequest(short="virtual:short"), yaml)
    assert spec.channel == "short"


def test_yaml_bus_options_are_typed_and_checked(clean_env: Path) -> None:
    bus = parse_config("bus:\n  interface: virtual\n  channel: x\n  fd: true\n  options:\n"
                       "    rx_queue_size: 5000\n    preserve_timestamps: false\n").bus  # fmt: skip
    assert bus.options == {"rx_queue_size": 5000, "preserve_timestamps": False}
    spec = resolve_bus(BusRequest(options=(("rx_queue_size", 10),)), bus)
    assert dict(spec.options) == {"rx_queue_size": 10, "preserve_timestamps": False} and spec.fd
    assert spec.origin("rx_queue_size") == "--bus-option rx_queue_size"
    assert spec.origin("preserve_timestamps") == "bus.options.preserve_timestamps"
    with pytest.raises(ConfigError, match=r"bus\.options\.x"):
        parse_config("bus:\n  options:\n    x: [1, 2]\n")
    with pytest.raises(UsageError, match=r"bus\.options\.channel"):
        resolve_bus(BusRequest(), parse_config("bus:\n  options:\n    channel: can0\n").bus)


def test_the_builtin_default_is_gone() -> None:
    assert BusConfig().interface is None and BusConfig().channel is None
    assert BusConfig().bitrate_or_default == 1_000_000  # what bus-load figures assume


@pytest.mark.parametrize(
    ("text", "key", "value"),
    [("tty_baudrate=115200", "tty_baudrate", 115200), ("fd=true", "fd", True),
     ("sleep_after_open=0.5", "sleep_after_open", 0.5), ("serial=AB12", "serial", "AB12"),
     ("index=0", "index", 0)],
)  # fmt: skip
def test_bus_options_are_typed(text: str, key: str, value: object) -> None:
    assert parse_option(text) == (key, value)
    assert type(parse_option(text)[1]) is type(value)


@pytest.mark.parametrize("text", ["nokey", "=1", "channel=can0", "interface=pcan"])
def test_bad_bus_options(text: str) -> None:
    with pytest.raises(UsageError, match="--bus-option"):
        parse_option(text)


def test_bus_options_reach_can_bus(
    clean_env: Path, spy: BusSpy, emulator: Emulator, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(capsys, *RUN, "--bus", f"virtual:{emulator.channel}",
                           "--bus-option", "rx_queue_size=5000", "--bus-option",
                           "preserve_timestamps=false")  # fmt: skip
    assert code == 0, err
    assert spy.kwargs[0]["rx_queue_size"] == 5000
    assert spy.kwargs[0]["preserve_timestamps"] is False


def test_fd_bus_carries_classic_frames(
    clean_env: Path, spy: BusSpy, emulator: Emulator, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(capsys, *RUN, "--bus", f"virtual:{emulator.channel}", "--fd")
    assert code == 0, err
    assert spy.kwargs[0]["protocol"] is can.CanProtocol.CAN_FD
    assert spy.frames and not any(f.is_fd for f in spy.frames)


def test_socketcan_bitrate_is_noted_as_ignored(
    clean_env: Path, spy: BusSpy, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(capsys, "status", "--bus", "socketcan:seahil-none0", "-b", "500000")
    assert code == 3, err  # no such interface (or no SocketCAN at all): a bus error
    note = next(ln for ln in err.splitlines() if "note" in ln)
    assert "socketcan ignores bitrate 500000 (-b/--bitrate)" in note and "ip link" in note
    assert "Traceback" not in err


def test_missing_vendor_library_is_a_bus_error_naming_it(
    clean_env: Path, spy: BusSpy, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(capsys, "status", "--bus", "kvaser:0")
    if code == 0:
        pytest.skip("Kvaser CANLIB is installed here")
    assert code == 3, err
    line = next(ln for ln in err.splitlines() if ln.startswith("sea-hil:"))
    assert line.startswith("sea-hil: bus error: kvaser:0: cannot open: Kvaser CANLIB")
    assert "Traceback" not in err and "NameError" not in err.replace("python-can: name", "")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["-i", "nonsense", "-c", "x"], "-i/--interface 'nonsense': unknown interface"),
        (["--bus", "virtual:x", "-c", "y"], "short form"),
        (["-i", "virtual"], "no CAN channel named for interface 'virtual'"),
        (["--bus", "virtual:x", "-b", "5000000"], "bus.bitrate: must be ≤"),
    ],
)
def test_bad_bus_settings_exit_2(
    argv: list[str], message: str, clean_env: Path, spy: BusSpy,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    code, _, err = run_cli(capsys, "run", "--no-log", *argv)
    assert code == 2, err
    assert message in err
    assert spy.channels == []
