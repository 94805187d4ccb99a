"""Actuator driver: wheel-space saturation (3.44-3.56) and the fixed-rate driver process."""
