"""Sensor figures (Bayer, noise, colour)."""

FIGURES: list = []
