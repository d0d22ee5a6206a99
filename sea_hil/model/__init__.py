"""SEA plant physics (no I/O, no clocks)."""
