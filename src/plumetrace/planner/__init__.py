"""The Adaptive Mission Planner (AMP) of Li, Farrell, Pang and Arrieta.

Pure and deterministic: messages in (:mod:`~plumetrace.planner.messages`), one command per planning cycle
out. No world, no simulator, no I/O, no randomness.
"""

from plumetrace.planner.amp import AdaptiveMissionPlanner
from plumetrace.planner.messages import Chem, Command, Declaration, FlowReading, Nav, Rejected
from plumetrace.planner.params import Mission, PlannerParams

__all__ = [
    "AdaptiveMissionPlanner",
    "Chem",
    "Command",
    "Declaration",
    "FlowReading",
    "Mission",
    "Nav",
    "PlannerParams",
    "Rejected",
]
