"""The MuJoCo world: MSL field, omnidirectional robots on Swedish wheels, ball, obstacles."""
