"""plumetrace: moth-inspired chemical plume tracing for autonomous underwater vehicles.

The core is the Adaptive Mission Planner (AMP) of Li, Farrell, Pang and Arrieta (``plumetrace.planner``),
around it a simulated near-shore ocean (``plumetrace.world``, ``plumetrace.sim``) and the paper's evaluation.
"""

__version__ = "0.1.0"
