"""CANopen device profiles used by sea-hil: CiA 402 drive and CiA 406 encoder.

Each profile has one object description from which both the host side (the controller's
view of the device) and the emulated device are built.
"""
