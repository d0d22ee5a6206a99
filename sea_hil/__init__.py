"""sea-hil: L1-adaptive resonance-ratio control of a series elastic actuator over CAN."""

__version__ = "0.1.0"
