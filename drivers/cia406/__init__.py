"""CiA 406 SEA link encoder: one EDS, host side and emulated device.

- :mod:`objects` — the EDS (``link_encoder.eds``) and object indices.
- :mod:`pdo` — the host's PDO plan for a dictionary (``encoder_pdos``) and our TPDO1 codec.
- :mod:`host` — :class:`EncoderHost`, the controller's 1 kHz view.
- :mod:`bringup` — SDO configuration before the loop.
- :mod:`device` — :class:`EmulatedEncoder`, the encoder played against a plant.
"""

from drivers.cia406.bringup import EncoderSetup, configure_encoder, encoder_configuration
from drivers.cia406.device import EmulatedEncoder, EncoderPlant
from drivers.cia406.host import EncoderFeedback, EncoderHost
from drivers.cia406.objects import EDS_PATH, Obj, load_od
from drivers.cia406.pdo import EncoderPdos, EncoderSample, encoder_pdos

__all__ = [
    "EDS_PATH",
    "EmulatedEncoder",
    "EncoderFeedback",
    "EncoderHost",
    "EncoderPdos",
    "EncoderPlant",
    "EncoderSample",
    "EncoderSetup",
    "Obj",
    "configure_encoder",
    "encoder_configuration",
    "encoder_pdos",
    "load_od",
]
