"""The simulation: the fixed-step loop, the wheel drive, the log, the metrics and the runner."""
