"""Default configuration files (TOML): robot, field, ball, sensor noise, timing, Zenoh session."""
