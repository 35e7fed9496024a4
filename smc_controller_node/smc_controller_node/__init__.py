"""Sliding-mode controller node: computes the torque command from each encoder sample."""
