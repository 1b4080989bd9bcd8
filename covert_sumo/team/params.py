"""The ``[team]`` section of a mission: its UAVs (``[[team.uav]]``) and targets, separation, hysteresis, relays.

With ``uavs = 1`` and ``targets = 1`` (the defaults) a mission is today's single-UAV mission and
nothing of the team runs. The caps bound a team replan's planning (:mod:`covert_sumo.team.tracker`):
at worst a probe per UAV and target and a plan per UAV, of about 20 ms each (median, ``covert-sumo bench``);
:data:`MAX_TARGETS` also bounds the splits one route offers (:mod:`covert_sumo.sim.split`).

The switch penalty's default, 5000 m, was chosen over 100 m on the six known routes, seeds 1-3, both
predictors, two UAVs, when every team replan probed every pair: fewer hand-offs per run at equal or
better pooled coverage. Now the incumbents keep their targets while their probes stay in their
zones, so the penalty decides only among the probes made once one does not. The relay defaults
(``relay_offset_m`` 0, ``relay_turn_rad`` pi/4) covered the most, 98.82 % pooled, against an offset
60 m behind the target and no turn rule (98.22-98.67 %) in ``scenarios/team-relay.toml`` (two UAVs,
the five routes other than west-oakland-3, seeds 1-3; REPORT, "A team of UAVs: where the relay
waits"); ``relay_ahead`` did not help on west-oakland-3 (78.86 % against 79.00 %,
``scenarios/team-ahead.toml``), so it is off.
The road look-ahead (``relay_turn_ahead_m`` 80 m) and gap filling (``relay_fill_gaps``) are on: with
both, two UAVs at one altitude covered 98.93 % pooled over the five routes with the route known
(``scenarios/team.toml``), against 98.57 % with neither (``scenarios/team-rules.toml``; seeds 1-10;
REPORT, "the relay rules before"); with the route hidden they gained nothing, 98.26 % against 98.28 %, until
the relays' branch turns (below: 98.99 %). The relays'
branch turns (``relay_branch_turns``) are on: with the route hidden the first relay waits past the sharp
turn of the heaviest branch that has one (:mod:`covert_sumo.team.relay`, rule 1a); two UAVs in 10 m
layers lost 63 of 8,542 slots over the five routes with it against 121 without (seeds 1-10), 78 of 8,869
against 130 (seeds 11-20), and with the 2 m zone margin 52 against 135 and 60 against 129
(``scenarios/team-branch-turns.toml``; REPORT, "the relays' branch turns"). A relay zone margin
(the relay's zones shrunk by 3-9 m more) was measured and removed (two UAVs in layers, before the
layers stopped replanning for horizontal closeness; ``git show d8503d1:results/REPORT.md``, "the
relay's zone margin and gap filling"): it raised coverage from 99.15 % to at most 99.30 % without
gap filling, and with it lowered it (99.33 % at 6 m against 99.38 %). Dealing the relays by coverage
(``relay_by_coverage``) kept both of two targets that part >= 95 % after the split in every run of
three UAVs over the five routes, 15 of 15, against 12 of 15 at one altitude and 13 of 15 in layers
with relay r serving target r mod M (``scenarios/team-split.toml``, ``team-split-best.toml``), on
seeds 1-3; over seeds 1-10 (in layers with the 2 m margin, ``scenarios/team-split-seeds.toml``) 42 of 49
(47 with the prediction's radius growing 0.5 m per slot), over seeds 11-20 42 of 49 (44;
``team-split-other-seeds.toml``).
The team's zone margin (``zone_margin_m``, every UAV's predicted zones shrunk by that much more) is off: 2 m
lowers the slots lost with the route known, and with it hidden only since the relays' branch turns (two UAVs,
the five routes other than west-oakland-3, seeds 1-10; REPORT, "the team's zone margin" and "altitude layers,
zone margin and gap filling"): route known, 99.44 % against 99.33 % in 10 m layers (48 against 57 of 8,542
slots lost; seeds 11-20, 45 (``scenarios/team-layers-seeds.toml``) against 55 without, an experiment) and
99.20 % against 98.93 % at one altitude; route hidden, 99.39 % against 99.26 % in layers and 99.17 %
against 98.99 % at one altitude (before the branch turns 98.42 % against 98.58 % and 98.19 % against
98.26 %). Making it the default would change every team figure, not measured again with it. It is
meant for a target a few metres off its prediction, beyond the prediction's radius e (a UAV at the
zone's edge is then out of the true zone).
(Measured and not kept, before the branch turns, an experiment: the margin only on predictions of one route,
not on a road-network mixture's branch zones; in layers with the route hidden 143 slots lost, against 135 with
it everywhere and 121 without.) Two targets that part, two UAVs (``scenarios/team-margin.toml`` beside
``team-split.toml`` and ``team-split-best.toml``): both >= 95 % after the split in 12 of 15 runs over the five
routes at one altitude with 2 m, against 10 of 15 without, and 13 against 12 of 15 in 10 m layers; 0 of 3 on
west-oakland-3 either way. The switching penalty in the best arm (10 m layers, 2 m margin, route known;
``scenarios/team-switch.toml``, REPORT "the switching penalty"): 0 lost 44 slots over the five routes, 5000 m
48 and 20000 m 61. At one altitude (an experiment outside the scenarios: two UAVs, the five routes x seeds
1-10, against the `team` batch's two-UAV runs, before the relays' branch turns) 0 lost 92 against 91 slots with
the route known and 158 against 149 with it hidden, so the default stays (not measured with two targets).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..config import MAX_V_MAX, MIN_V_MAX, MIN_W_MAX
from ..control import MAX_ZONE_MARGIN_M, Control
from ..errors import ConfigError
from ..params import Section, param
from ..vehicles import vehicle_names

MAX_UAVS = 8  # [UAVs] per mission
MAX_TARGETS = 4  # [targets] per mission: each needs its own split off the first target's route
MAX_TEAM_DISTANCE_M = 1000.0  # [m] largest separation, start spacing or relay offset (beyond, no zone is shared)
MAX_SWITCH_PENALTY_M = 1.0e6  # [m] of objective
# The baselines step towards a point whether or not it lies in the zone they were given, so they keep no separation:
# a team plans with a DP (or a plug-in planner that keeps to FlightZone.contains).
ZONE_BLIND_PLANNERS = ("random", "follow-me", "orbit")


@dataclass(frozen=True)
class TeamUav(Section):
    """One more UAV of the team (``[[team.uav]]``, entry n is UAV n; UAV 0 is the mission's ``[uav]``).

    Every key left out is UAV 0's: the vehicle model, its limits (a model other than UAV 0's brings
    its own defaults, :mod:`covert_sumo.vehicles`, which the limits given here override) and the
    start (``team.start_spacing_m`` to the left per UAV). The slot and flight height are the team's.
    """

    model: str | None = param(None, choices=vehicle_names, help="vehicle model (default: [uav] model)")
    v_min: float | None = param(None, unit="m/s", ge=0.0, le=MAX_V_MAX, help="least airspeed (default: the model's)")
    v_max: float | None = param(None, unit="m/s", ge=MIN_V_MAX, le=MAX_V_MAX, help="Vmax (default: the model's)")
    w_max: float | None = param(None, unit="rad/s", ge=MIN_W_MAX, help="Wmax (default: the model's)")
    start_forward_m: float = param(0.0, unit="m", ge=-MAX_TEAM_DISTANCE_M, le=MAX_TEAM_DISTANCE_M,
                                   help="start this far ahead of UAV 0's start, along its heading")
    start_left_m: float | None = param(None, unit="m", ge=-MAX_TEAM_DISTANCE_M, le=MAX_TEAM_DISTANCE_M,
                                       help="start this far to the left of UAV 0's start (default: n * "
                                            "team.start_spacing_m for UAV n)")
    start_heading_rad: float = param(0.0, unit="rad", ge=-math.pi, le=math.pi,
                                     help="start heading relative to UAV 0's")


@dataclass(frozen=True)
class Team(Section):
    """A team of UAVs following the target (:mod:`covert_sumo.team`)."""

    uavs: int = param(1, ge=1, le=MAX_UAVS, unit="UAVs", flag="--uavs",
                      help="K, the UAVs of the team (1: the single-UAV mission; up to 8, what a replan plans in time)")
    targets: int = param(1, ge=1, le=MAX_TARGETS, unit="targets", flag="--targets",
                         help="M, the targets followed (SUMO missions; targets 1..M-1 leave with the first on its "
                              "route and part from it at intersections, seeded: covert_sumo.sim.split)")
    routes: tuple[str, ...] = param((), help="SUMO missions: the routes of targets 1..M-1, each a known route name or "
                                           "its edge IDs separated by spaces (default: routes that part from the "
                                           "first target's at junctions, seeded: covert_sumo.sim.split; routes past "
                                           "target M-1 are not driven)")
    separation_m: float = param(10.0, unit="m", ge=0.0, le=MAX_TEAM_DISTANCE_M,
                                help="least distance between two UAVs at any time: horizontal (every plan in its "
                                     "zones keeps it, waypoints separation_m + v_max * slot_s apart), or vertical "
                                     "with layer_spacing_m")
    switch_penalty_m: float = param(5000.0, unit="m", ge=0.0, le=MAX_SWITCH_PENALTY_M,
                                    help="hysteresis: once an incumbent's probe leaves its target's zones, the "
                                         "objective another UAV must gain over it to take the target (below 1e4 m, "
                                         "a UAV whose plan stays in the zones takes it)")
    start_spacing_m: float = param(40.0, unit="m", ge=0.0, le=MAX_TEAM_DISTANCE_M,
                                   help="UAV i starts i * start_spacing_m to the left of UAV 0's start (the paper's, "
                                        "60 m ahead of the target), same heading; without layers at least "
                                        "separation_m + v_max * slot_s")
    layer_spacing_m: float = param(0.0, unit="m", ge=0.0, le=MAX_TEAM_DISTANCE_M,
                                   help="0: one altitude, the separation is horizontal (the plans keep it); at least "
                                        "separation_m: UAV i flies i * layer_spacing_m above UAV 0, the separation "
                                        "is vertical and every UAV plans in the plain zones")
    relay_offset_m: float = param(0.0, unit="m", ge=-MAX_TEAM_DISTANCE_M, le=MAX_TEAM_DISTANCE_M,
                                  help="a relay without a branch to cover flies the zones of a virtual target this far "
                                       "along the target's heading (negative: behind; 0: the target's own zones)")
    relay_ahead: bool = param(False, help="a relay without a branch or turn to cover waits ahead, in the zone of the "
                                          "last predicted pose, when the target is predicted faster than the UAV's "
                                          "v_max")
    uav: tuple[TeamUav, ...] = param((), flag="", help="UAVs 1, 2, ... of the team, each its own vehicle model, "
                                                         "limits and start ([[team.uav]]; the UAVs past the list fly "
                                                         "UAV 0's [uav]; entries past UAV uavs - 1 are not flown, so a "
                                                         "grid over uavs keeps one fleet)")
    relay_turn_ahead_m: float = param(80.0, unit="m", ge=0.0, le=MAX_TEAM_DISTANCE_M,
                                      help="with a predictor that knows the road (route-aware; road-network: its most "
                                           "probable branch, and each branch's own road for relay_branch_turns), a "
                                           "relay also looks this far along the target's road for a turn sharper "
                                           "than relay_turn_rad that the prediction does not reach (a target "
                                           "stopped before a turn) and waits in the zone past it (0: only the "
                                           "prediction)")
    relay_fill_gaps: bool = param(True, help="a relay holds its target's coming zone while the UAV assigned to it "
                                             "plans to end the coming slot outside its zone (a recovery or its "
                                             "approach), replanning every slot of that gap")
    relay_by_coverage: bool = param(True, help="with several targets, relays are dealt to the targets in order of "
                                                "the share of their slots covered so far, the least covered first "
                                                "(off: relay r serves target r mod M)")
    zone_margin_m: float = param(0.0, unit="m", ge=0.0, le=MAX_ZONE_MARGIN_M,
                                 help="with two or more UAVs, every UAV plans in predicted zones shrunk by this much "
                                      "more than control.zone_margin_m (added to the prediction's radius e), so a "
                                      "target a few metres off its prediction still has the UAV in its zone (0: a "
                                      "lone UAV's zones; 2 m gains with the route known and hidden: module "
                                      "docstring)")
    relay_branch_turns: bool = param(True, help="with the route hidden (a road-network mixture), the first relay "
                                                 "waits past the sharp turn (sharper than relay_turn_rad) of the "
                                                 "heaviest branch that has one, in its prediction or within "
                                                 "relay_turn_ahead_m on its road, the next fly the other branches "
                                                 "(off: relay r flies branch r's zones)")
    relay_turn_rad: float = param(math.pi / 4.0, unit="rad", ge=0.0, le=math.pi,
                                  help="a relay waits behind the road after a coming turn sharper than this (the "
                                       "predicted heading change over the horizon, or on the road ahead; with the "
                                       "route hidden, of the branch it takes; pi: never, and relay_branch_turns off)")

    def check(self) -> None:
        """At least M - 1 ``routes``, or none; no route is 'auto' or empty."""
        if self.routes and len(self.routes) < self.targets - 1:
            raise ConfigError(f"routes has {len(self.routes)} entries with targets = {self.targets}: accepted are at "
                              f"least targets - 1 = {self.targets - 1} routes (targets 1..M-1; target 0 drives "
                              "sim.route) or none (split routes)")
        if any(r.strip() in ("", "auto") for r in self.routes):
            raise ConfigError(f"routes = {list(self.routes)!r}: accepted are known route names or edge IDs separated "
                              "by spaces (not 'auto' or empty: leave routes out for seeded split routes)")

    def member_control(self, control: Control) -> Control:
        """The ``[control]`` every UAV of the team flies with: ``control`` with ``zone_margin_m`` added when K >= 2.

        A lone UAV (K = 1) flies ``control`` itself, so its mission stays the single-UAV one.
        """
        if self.uavs < 2 or self.zone_margin_m == 0.0:
            return control
        return dataclasses.replace(control, zone_margin_m=control.planning_margin_m + self.zone_margin_m)

    def start_offsets_m(self) -> list[tuple[float, float, float]]:
        """Per UAV, its start relative to UAV 0's: (forward [m], left [m], heading [rad]); UAV 0's is (0, 0, 0)."""
        out = [(0.0, 0.0, 0.0)]
        for n in range(1, self.uavs):
            entry = self.uav[n - 1] if n <= len(self.uav) else TeamUav()
            left = entry.start_left_m if entry.start_left_m is not None else n * self.start_spacing_m
            out.append((entry.start_forward_m, left, entry.start_heading_rad))
        return out

    @property
    def layered(self) -> bool:
        """True when the UAVs fly in altitude layers (the separation is vertical)."""
        return self.layer_spacing_m > 0.0

    def layer_heights_m(self, uavs: int | None = None) -> list[float]:
        """Per UAV of ``uavs`` (default the section's), its height above UAV 0's altitude [m] (0 without layers)."""
        return [i * self.layer_spacing_m for i in range(self.uavs if uavs is None else uavs)]
