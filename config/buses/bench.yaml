# A real bench: SocketCAN can0 at 1 Mbit/s (set the bitrate with `ip link` on the host).
bus:
  interface: socketcan
  channel: can0
  bitrate: 1000000
