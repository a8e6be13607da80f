"""``amp-bayes``: the AMP's search and tracking with a Bayesian source map for the declaration, and a fly-by.

The AMP's own Find-Plume, Track-In/Track-Out and Reacquire-Plume (the same behavior classes, updated in the same
order as in :mod:`plumetrace.planner.strategies.amp`) steer the vehicle; the paper's last-detection-point box is
replaced by the source likelihood map of Pang and Farrell (IEEE Trans. SMC-B 36(5), 2006;
:mod:`plumetrace.planner.source_map`), updated at every planning cycle from the detection or non-detection at
the vehicle's position through the recorded flow. The strategy declares when the posterior mass within
``radius_m`` of the map's peak reaches ``mass``; the declared point is the posterior mean of those cells.

Then, before the core's Go-To-Goal and home, it flies the fly-by of the paper's future work (Section VI;
:mod:`plumetrace.planner.flyby`): two legs across the flow, up-flow and down-flow of the declared point. The
verdict (confirmed: chemical down-flow and none up-flow) is reported in the fly-by's command notes and kept in
:attr:`AmpBayes.confirmed`; the map keeps learning from the fly-by's observations either way.

Priorities within the strategy (high to low): fly-by, Track-In/Track-Out, Reacquire, Find-Plume.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from plumetrace.planner.behaviors.base import NO_FLOW, Blocked, Proposal
from plumetrace.planner.behaviors.find_plume import FindPlume
from plumetrace.planner.behaviors.maintain_plume import MaintainPlume
from plumetrace.planner.behaviors.reacquire import Reacquire
from plumetrace.planner.flyby import FlyBy
from plumetrace.planner.params import Mission
from plumetrace.planner.paramspec import param
from plumetrace.planner.perception import Percept
from plumetrace.planner.source_map import FlowHistory, SourceMap, observe
from plumetrace.planner.strategies.map_params import MapParams
from plumetrace.planner.strategy import own_parameters
from plumetrace.planner.subsumption import arbitrate


@dataclass(frozen=True)
class AmpBayesParams(MapParams):
    """``[planner.amp-bayes]``: the map, the declaration rule and the fly-by."""

    TABLE: ClassVar[str] = "planner.amp-bayes"

    # Chosen on the calibrated ocean (seeds 1000-1003 of the seven presets, validation/tune_strategy.py; see
    # docs/strategies.md): dye reaches 2 m altitude about 10 m down-flow (ages near 100 s), the plume's
    # meander widens its footprint, and consecutive cycles share most of their information.
    min_age_s: float = param(100.0, 0.0, None, "s", "youngest filament age seen at the vehicle's altitude")
    diffusivity_m2_s: float = param(0.1, 0.0, None, "m^2/s", "spreading about the recorded flow's path")
    exponent: float = param(0.15, 0.0, 1.0, "", "power each cycle's likelihood is raised to", lo_open=True)

    flyby_offset_m: float = param(15.0, 0.0, None, "m", "fly-by legs' distance up-flow and down-flow", lo_open=True)
    flyby_half_width_m: float = param(15.0, 0.0, None, "m", "fly-by legs' half length", lo_open=True)
    upflow_margin_m: float = param(5.0, 0.0, None, "m", "a fly-by detection farther up-flow than this refutes")


class AmpBayes:
    """The strategy for one mission: the ``[planner]`` keys for the AMP's behaviors, ``[planner.amp-bayes]``
    (:class:`AmpBayesParams`) for the map and the fly-by."""

    name: ClassVar[str] = "amp-bayes"
    behaviors: ClassVar[tuple[str, ...]] = ("find_plume", "track_in", "track_out", "reacquire", "fly_by")
    parameters: ClassVar[type[Any] | None] = AmpBayesParams
    summary: ClassVar[str] = (
        "the AMP's search and tracking; declares from a Bayesian source map over the OpArea, then a cross-flow fly-by"
    )
    reference: ClassVar[str] = (
        "Pang and Farrell, Chemical plume source localization, IEEE Trans. Systems, Man, and Cybernetics B 36(5), 2006"
    )

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.params = params = own_parameters(mission, AmpBayes)
        prm, area = mission.params, mission.oparea
        self.find_plume = FindPlume(area, prm.dtheta_up_deg, prm.dtheta_down_deg, prm.find_timeout_s)
        self.maintain_plume = MaintainPlume(prm.beta_deg)
        self.reacquire = Reacquire(area, prm.d_leaf_m, prm.n_re)
        model = params.model()
        self.map = SourceMap(area.x_min, area.x_max, area.y_min, area.y_max, params.cell_m, model)
        self.history = FlowHistory(model.max_age_s)
        self._declared: tuple[float, float] | None = None
        self.flyby: FlyBy | None = None
        self.confirmed: bool | None = None  # the fly-by's verdict, once flown

    def declared(self) -> tuple[float, float] | None:
        return self._declared

    def handback(self) -> str | None:
        return "Find-Plume search timed out" if self.find_plume.timed_out else None

    def holds_goal(self) -> bool:
        """True while the fly-by is flown: the core's Go-To-Goal waits for it."""
        return self.flyby is not None

    def plan(self, p: Percept) -> Proposal | Blocked | None:
        observe(self.map, self.history, p)
        self.maintain_plume.update(p)
        self.reacquire.update(p, self.maintain_plume)
        self._declaration(p)
        engaged = not self.maintain_plume.active and not self.reacquire.active and self._declared is None
        self.find_plume.update(p, engaged)
        return arbitrate(
            (
                self._flyby_proposal(p),
                self.maintain_plume.propose(p),
                self.reacquire.propose(p),
                self.find_plume.propose(p),
            )
        )

    def _declaration(self, p: Percept) -> None:
        if self.flyby is not None:
            self.flyby.observe((p.x, p.y), p.detection)
            if self.flyby.done:
                self.confirmed = self.flyby.confirmed
                self.flyby = None
            return
        if self._declared is not None or self.map.updates == 0 or p.flow_dir is None:
            return
        prm = self.params
        mass, point = self.map.concentration(prm.radius_m)
        if mass < prm.mass:
            return
        self._declared = point
        self.flyby = FlyBy(
            self.mission.oparea,
            point,
            p.flow_dir,
            (p.x, p.y),
            prm.flyby_offset_m,
            prm.flyby_half_width_m,
            prm.upflow_margin_m,
        )

    def _flyby_proposal(self, p: Percept) -> Proposal | Blocked | None:
        fb = self.flyby
        if fb is None:
            return None
        if p.flow_dir is None:
            return Blocked("fly_by", NO_FLOW)
        note = f"fly-by: {fb.detections_down} detections down-flow, {fb.detections_up} up-flow"
        return Proposal("fly_by", fb.route.heading((p.x, p.y)), note=note)
