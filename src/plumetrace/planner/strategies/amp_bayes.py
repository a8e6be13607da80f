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

With ``checks`` > 0 the fly-by comes first (confirm before declaring): the map's candidate is not declared but
checked. A confirmed candidate is declared (protocol v1 still declares once; no second fly-by). A refuted one is
remembered and the map is down-weighted around it: the posterior within ``refute_radius_m`` of the refuted point
is multiplied by ``refute_weight``; the AMP's behaviors then resume the search and tracking, and a later
candidate whose point lies within ``refute_radius_m`` of a refuted one is neither checked nor declared. After
``checks`` refutations the next candidate is declared first and checked after, as with ``checks`` = 0, so that
a mission still ends with a declaration.

Priorities within the strategy (high to low): fly-by, Track-In/Track-Out, Reacquire, Find-Plume; Find-Plume's
search (and its timeout) waits while a fly-by is flown.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from plumetrace.planner.behaviors.base import Blocked, Proposal
from plumetrace.planner.behaviors.find_plume import FindPlume
from plumetrace.planner.behaviors.maintain_plume import MaintainPlume
from plumetrace.planner.behaviors.reacquire import Reacquire
from plumetrace.planner.confirm import Confirmation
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
    # meander widens its footprint, and consecutive cycles share most of their information. The age window
    # reaches the plume's age where the vehicle first meets it (up to about 3000 s at these presets' 0.04-0.1
    # m/s; seeds 1000-1019): a shorter one cannot explain a far down-flow detection by the true source and
    # pulls the map down-flow (issue 25, item 2).
    min_age_s: float = param(100.0, 0.0, None, "s", "youngest filament age seen at the vehicle's altitude")
    max_age_s: float = param(3000.0, 0.0, None, "s", "oldest filament age considered", lo_open=True)
    diffusivity_m2_s: float = param(0.1, 0.0, None, "m^2/s", "spreading about the recorded flow's path")
    exponent: float = param(0.15, 0.0, 1.0, "", "power each cycle's likelihood is raised to", lo_open=True)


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
        self.params = params = own_parameters(mission, type(self))
        prm, area = mission.params, mission.oparea
        self.find_plume = FindPlume(area, prm.dtheta_up_deg, prm.dtheta_down_deg, prm.find_timeout_s)
        self.maintain_plume = MaintainPlume(prm.beta_deg)
        self.reacquire = Reacquire(area, prm.d_leaf_m, prm.n_re)
        model = params.model()
        self.map = SourceMap(area.x_min, area.x_max, area.y_min, area.y_max, params.cell_m, model)
        self.history = FlowHistory(model.max_age_s)
        self.weights = params.weights()
        self.confirmation = Confirmation(area, params, self.map, fly_after=True, ready=self._ready)

    def declared(self) -> tuple[float, float] | None:
        return self.confirmation.declared

    @property
    def flyby(self) -> FlyBy | None:
        """The fly-by being flown (a check before the declaration, or after it), else None."""
        return self.confirmation.flyby

    @property
    def confirmed(self) -> bool | None:
        """The fly-by's verdict on the declared point, once flown."""
        return self.confirmation.confirmed

    @property
    def candidate(self) -> tuple[float, float] | None:
        """The candidate being checked before its declaration (checks > 0), planning m."""
        return self.confirmation.candidate

    @property
    def refuted(self) -> list[tuple[float, float]]:
        """The candidates the fly-by refuted, planning m."""
        return self.confirmation.refuted

    def handback(self) -> str | None:
        return "Find-Plume search timed out" if self.find_plume.timed_out else None

    def holds_goal(self) -> bool:
        """True while the fly-by is flown: the core's Go-To-Goal waits for it."""
        return self.flyby is not None

    def plan(self, p: Percept) -> Proposal | Blocked | None:
        observe(self.map, self.history, p, self.weights)
        self.maintain_plume.update(p)
        self.reacquire.update(p, self.maintain_plume)
        self.confirmation.step(p)
        idle = self.declared() is None and self.flyby is None
        engaged = not self.maintain_plume.active and not self.reacquire.active and idle
        self.find_plume.update(p, engaged)
        return arbitrate(
            (
                self.confirmation.proposal(p),
                self.maintain_plume.propose(p),
                self.reacquire.propose(p),
                self._search(p),
            )
        )

    def _search(self, p: Percept) -> Proposal | Blocked | None:
        """The lowest-priority proposal: Find-Plume's (a fleet's strategy may search otherwise)."""
        return self.find_plume.propose(p)

    def _ready(self, mass: float, point: tuple[float, float]) -> bool:
        """Whether the map's candidate ``point`` (planning m), holding posterior ``mass`` within ``radius_m``, is
        declared (or checked): its mass reaches ``mass`` (a fleet's strategy may also weigh its peers)."""
        return mass >= self.params.mass
