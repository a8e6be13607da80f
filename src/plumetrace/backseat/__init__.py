"""Backseat-driver interfaces around the same planner: protocol v1 (JSON Lines) and its transports."""
