"""CANopen device profiles used by sea-hil: CiA 402 drive and CiA 406 encoder.

Each profile has one object description from which both the host side (the controller's
view of the device) and the emulated device are built. Stands alone (imports nothing from
sea-hil): its errors are in :mod:`drivers.errors`, the increments ↔ radians scale shared with
the simulator in :mod:`drivers.scale` (neither imports python-can).
"""
