"""CiA 402 SEA drive (cyclic synchronous torque): one EDS, host side and emulated device.

- :mod:`objects` — the EDS (``sea_drive.eds``) and object indices.
- :mod:`pdo` — RPDO1/TPDO1/TPDO2 codecs, laid out by the EDS.
- :mod:`state_machine` — statusword/controlword/transition tables.
- :mod:`host` — :class:`DriveHost`, the controller's 1 kHz view.
- :mod:`bringup` — SDO configuration before the loop.
- :mod:`device` — :class:`EmulatedDrive`, the drive played against a plant.
"""

from drivers.cia402.bringup import DriveSetup, configure_drive, drive_configuration
from drivers.cia402.device import DrivePlant, EmulatedDrive
from drivers.cia402.host import DriveFeedback, DriveHost, DriveStep
from drivers.cia402.objects import EDS_PATH, AbortConnectionOption, Obj, load_od
from drivers.cia402.pdo import DriveCommand, DriveStatus, DriveVelocity
from drivers.cia402.state_machine import Controlword, DriveState, DriveTarget, state_of

__all__ = [
    "EDS_PATH",
    "AbortConnectionOption",
    "Controlword",
    "DriveCommand",
    "DriveFeedback",
    "DriveHost",
    "DrivePlant",
    "DriveSetup",
    "DriveState",
    "DriveStatus",
    "DriveStep",
    "DriveTarget",
    "DriveVelocity",
    "EmulatedDrive",
    "Obj",
    "configure_drive",
    "drive_configuration",
    "load_od",
    "state_of",
]
