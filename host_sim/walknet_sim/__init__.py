"""Walknet host simulator: six unmodified firmware leg agents on a simulated CAN bus."""

__version__ = "0.1.0"
