"""CiA 402 SEA drive (cyclic synchronous torque): one EDS, host side and emulated device.

- :mod:`objects` — the EDS (``sea_drive.eds``) and object indices.
- :mod:`pdo` — the host's PDO plan for a dictionary (``drive_pdos``) and our EDS's codecs.
- :mod:`state_machine` — statusword/controlword/transition tables.
- :mod:`host` — :class:`DriveHost`, the controller's 1 kHz view.
- :mod:`bringup` — SDO configuration before the loop.
- :mod:`device` — :class:`EmulatedDrive`, the drive played against a plant.
"""

from drivers.cia402.bringup import DriveSetup, configure_drive, drive_configuration
from drivers.cia402.device import DrivePlant, EmulatedDrive
from drivers.cia402.host import DriveFeedback, DriveHost, DriveStep
from drivers.cia402.objects import EDS_PATH, AbortConnectionOption, Obj, load_od
from drivers.cia402.pdo import DriveCommand, DrivePdos, DriveStatus, DriveVelocity, drive_pdos
from drivers.cia402.state_machine import Controlword, DriveState, DriveTarget, state_of

__all__ = [
    "EDS_PATH",
    "AbortConnectionOption",
    "Controlword",
    "DriveCommand",
    "DriveFeedback",
    "DriveHost",
    "DrivePdos",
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
    "drive_pdos",
    "load_od",
    "state_of",
]
