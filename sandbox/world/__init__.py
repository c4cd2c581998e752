"""The world model: levels, the robot, reference trajectories, value types, errors, registries."""
