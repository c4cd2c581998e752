"""Tools on top of the simulation: ICR identification, batch physics and sweeps."""
