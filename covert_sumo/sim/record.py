"""The record of a co-simulated mission: what was asked, what was flown, what SUMO recorded, and the run's facts.

:func:`covert_sumo.sim.cosim.run_mission` returns a :class:`MissionRecord` (in the manner of
python-control's result objects): ``record.result`` is the core
:class:`~covert_sumo.mission.MissionResult` (tracks, decisions, per-slot metrics and the core
summary of :func:`covert_sumo.metrics.summarise`), ``record.columns`` the per-observation
values SUMO gave (lanes, z, lon/lat, the 3-D view), ``record.facts`` the typed
:class:`RunFacts` of the run; ``to_summary()`` is what ``summary.json["metrics"]`` holds and
``to_pandas()`` the ``steps.csv`` table as a DataFrame.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from covert_sumo.mission import MissionResult
from covert_sumo.model import Mission
from covert_sumo.prediction import TargetObservation
from covert_sumo.results.table import StepTable
from covert_sumo.results.writer import SumoColumns, step_table
from covert_sumo.team.metrics import TEAM_NUMBERS, team_summary
from covert_sumo.team.tracker import TeamFlight


@dataclass(frozen=True)
class RunFacts:
    """What a SUMO run adds to the core metrics (the keys of ``summary.json["metrics"]`` beyond them)."""

    end_reason: str  # arrived | removed | teleported | max-slots | sumo-died | target-left (another target's)
    end_detail: str
    interrupted: bool  # teleported, removed or sumo-died: the run was cut short
    target_faster_than_vmax_slots: int
    sim_seconds: float  # [s]
    wall_s: float  # [s] the whole call, network loading and an oracle's recording run included
    real_time_factor: float  # simulated / wall seconds
    network: str  # the .net.xml flown on
    from_osm: bool
    route_label: str  # known route name, auto or custom
    route: tuple[str, ...]  # edge IDs
    route_length_m: float  # [m] driving distance
    planner: str
    predictor: str
    prediction_speed_model: str | None  # a predictor with a speed model (route-aware)
    prediction_signal_timing: bool
    replan_mode: str
    seed: int
    lam: float  # lambda
    target_nominal_speed_mps: float | None  # [m/s] with slots_to_finish
    target_stopped_slots: int
    background_vehicles: int
    predictor_fallbacks: int  # predictions that fell back to constant velocity
    oracle_max_track_deviation_m: float | None  # [m] recorded vs flown target track (oracle only)
    first_time_s: float  # [s] SUMO time of the first observation
    altitude_mode: str
    altitude_m: float | None  # [m] above the target (above-target mode)
    altitude_asl_m: float | None  # [m] above sea level (sea-level mode)
    view: Mapping[str, float]  # the 3-D view aggregates (covert_sumo.terrain.view_summary)
    branches: Mapping[str, float | int | None]  # branch statistics (covert_sumo.sim.cosim.branch_summary)
    other_routes: tuple[tuple[str, ...], ...] = ()  # edge IDs of targets 1..M-1 (covert_sumo.sim.split)

    def to_summary(self) -> dict[str, object]:
        """The facts as ``summary.json`` keys (``lambda`` for ``lam``, the view and branch aggregates flat)."""
        data = asdict(self)
        view = data.pop("view")
        branches = data.pop("branches")
        data["lambda"] = data.pop("lam")
        data["route"] = list(self.route)
        data["other_routes"] = [list(r) for r in self.other_routes]
        order = [k for k in data if k != "lambda"]
        order.insert(order.index("seed") + 1, "lambda")
        return {**{k: data[k] for k in order}, **view, **branches}


@dataclass(frozen=True)
class MissionRecord:
    """A co-simulated mission (see the module docstring)."""

    mission: Mission
    result: MissionResult
    columns: SumoColumns  # K+1 values per name
    facts: RunFacts
    targets_observed: tuple[tuple[TargetObservation, ...], ...]  # per target (target 0 first), its observations 0..K
    team: TeamFlight | None = None  # every UAV's flight, with [team] uavs > 1 (``result`` is UAV 0's)

    def to_summary(self) -> dict[str, object]:
        """The core metrics and the run's facts: ``summary.json["metrics"]`` (with a team, also ``team``)."""
        summary = {**self.result.summary, **self.facts.to_summary()}
        if self.team is not None:
            team = team_summary(self.team, self.mission)
            summary.update({key: team[key] for key in TEAM_NUMBERS})  # flat, for a batch's runs.csv and aggregates
            summary["team"] = team
        return summary

    def steps(self) -> StepTable:
        """The ``steps.csv`` table, typed by the run-folder schema."""
        return step_table(self.result, self.columns, w_max=self.mission.uav.w_max, shape=self.mission.zone)

    def to_pandas(self) -> Any:
        """The ``steps.csv`` table as a pandas DataFrame."""
        return self.steps().to_pandas()
