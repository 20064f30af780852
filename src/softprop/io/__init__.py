"""Trajectory (HDF5) and summary (JSON) output."""
