"""One position scale: what a device encodes, its host decodes and ``sim`` quantises agree."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from drivers_harness import FakeDrivePlant, FakeEncoderPlant
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.cia301 import NmtCommand, make_nmt, make_sync
from drivers.cia301.device_node import DeviceNode
from drivers.cia301.host_node import HostNode
from drivers.cia402 import DriveHost, EmulatedDrive
from drivers.cia406 import EmulatedEncoder, EncoderHost
from drivers.scale import PositionScale
from sea_hil.model.encoder import quantise

ANGLES = st.floats(-50.0, 50.0, allow_nan=False)  # rad: a few turns either way
RESOLUTIONS = st.sampled_from([16, 1000, 1 << 12, 1 << 17, 1 << 19, 10_000_019])


def test_scale_factors_are_the_reference_expressions() -> None:
    # the float expressions the bit-exact sim was built on (issue 11: written in five places)
    n = 131072
    s = PositionScale(n)
    assert s.inc_per_rad == n / (2.0 * math.pi) and s.rad_per_inc == 2.0 * math.pi / n
    assert s.to_increments(2 * math.pi) == n and s.to_increments(-math.pi) == -n // 2
    with pytest.raises(ValueError, match="increments_per_rev must be positive"):
        PositionScale(0)


def encoder_pair(q_rad: float, n: int) -> tuple[DeviceNode, HostNode, int]:
    device = EmulatedEncoder(FakeEncoderPlant(q_rad=q_rad), increments_per_rev=n)
    return device, EncoderHost(increments_per_rev=n), 2  # node 2


def drive_pair(theta_rad: float, n: int) -> tuple[DeviceNode, HostNode, int]:
    device = EmulatedDrive(FakeDrivePlant(theta_rad=theta_rad), increments_per_rev=n)
    return device, DriveHost(increments_per_rev=n), 1  # node 1


@pytest.mark.parametrize("pair", [encoder_pair, drive_pair])
@settings(max_examples=200, deadline=None)
@given(angle_rad=ANGLES, n=RESOLUTIONS)
def test_device_host_and_sim_agree_bit_for_bit(
    pair: Callable[[float, int], tuple[DeviceNode, HostNode, int]], angle_rad: float, n: int
) -> None:
    device, host, node_id = pair(angle_rad, n)
    device.boot(0)
    device.receive(make_nmt(NmtCommand.START, node_id), 0)
    for frame in device.receive(make_sync(), 1):
        host.receive(frame, 1)
    assert isinstance(host, DriveHost | EncoderHost) and host.feedback.samples == 1
    position_rad = host.feedback.position_rad
    assert position_rad == quantise(angle_rad, n)  # == on purpose: bit-exact
    assert position_rad == round(angle_rad * (n / (2.0 * math.pi))) * (2.0 * math.pi / n)
