"""Fault injection on the CAN side, one module per side (the spec: ``sea_hil.injection``).

``device_filter``: what the emulated devices really put on the bus (drop, delay, freeze, noise,
EMCY, heartbeat stop), handed to the plant emulator. ``host_bus``: a python-can bus wrapper
whose sends and receives fail (ENOBUFS, bus off), handed to the controller node in place of
its bus. Only the session (and the CLI's run and emulate paths) wire them in.
"""
