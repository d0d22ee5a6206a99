"""Runtime: bus opening, clocks, the controller node loop and the emulator node loop."""
