"""The AMP's behaviors, one module each (paper Sections III-V).

Every behavior perceives and keeps its state every cycle (``update``); ``propose`` returns its command
(:class:`~plumetrace.planner.behaviors.base.Proposal`), :class:`~plumetrace.planner.behaviors.base.Blocked`
when it should steer but cannot (no flow estimate yet), or ``None`` when inactive. Arbitration
(:mod:`plumetrace.planner.subsumption`) only decides whose command goes out.
"""
