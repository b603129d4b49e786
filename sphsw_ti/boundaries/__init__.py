"""Boundaries: specs and time series, ghost particles, and the water booked through open ends."""
