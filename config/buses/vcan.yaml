# CI's vcan tier: SocketCAN vcan0 (tools/vcan-setup.sh creates it).
bus:
  interface: socketcan
  channel: vcan0
