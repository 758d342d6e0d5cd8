"""Guidance laws, autopilots and complete controllers (one law a file)."""
