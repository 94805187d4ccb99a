"""Perception: ball and obstacle estimates from the noisy omnidirectional camera."""
