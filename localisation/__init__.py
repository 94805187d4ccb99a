"""Localisation: pose and velocity from wheel encoders, rate gyro and self-localisation fixes."""
