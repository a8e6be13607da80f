"""The simulated near-shore ocean: flow, filament plume, vehicle, sensors and navigation.

Knows nothing of the planner: it produces truth, sensor readings and navigated state, nothing else.
All coordinates are North-East metres (``north``, ``east``) about the scenario's N-E origin; altitude is
metres above the (flat) bottom; velocities are m/s in N-E components; headings are compass degrees.
"""
