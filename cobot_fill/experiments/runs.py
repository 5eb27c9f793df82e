"""What a sweep runs and keeps (``docs/experiments.md``): run specs from ``--vary`` values and seeds, each
with an id derived from its variant and seed; the summary a scenario run gives back; and ``runs.jsonl``,
the store of records that a killed writer cannot tear. No Ray here (:mod:`cobot_fill.experiments.sweep`
runs them).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from cobot_fill.task.causes import PlacementFailure


class SweepError(Exception):
    """A sweep cannot start or go on (bad arguments, a folder holding another sweep, Ray missing)."""



# ----- what a sweep runs -----

def parse_seeds(text: str) -> range:
    """``A:B`` -> seeds A, A+1, ..., B-1 (``N`` alone: 0..N-1)."""
    first, sep, last = text.partition(":")
    try:
        start, stop = (int(first), int(last)) if sep else (0, int(first))
    except ValueError:
        raise SweepError(f"--seeds {text!r}: expected A:B (seeds A to B-1), e.g. 0:4") from None
    if start < 0 or stop <= start:
        raise SweepError(f"--seeds {text!r}: expected 0 <= A < B")
    return range(start, stop)


def _split_top_level(text: str) -> list[str]:
    """Split on commas outside brackets and quotes (``[1, 2],[3, 4]`` is two values)."""
    parts, depth, quote, current = [], 0, "", []
    for char in text:
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
            continue
        current.append(char)
    parts.append("".join(current).strip())
    return parts


def parse_vary(text: str) -> tuple[str, list[str]]:
    """``KEY=V1,V2,...`` -> (KEY, [V1, V2, ...]); values are TOML (a bare word is a string)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise SweepError(f"--vary {text!r}: expected KEY=V1,V2,... e.g. controller.k_low_n_per_m=150,300")
    parts = _split_top_level(values)
    if any(not p for p in parts):
        raise SweepError(f"--vary {text!r}: an empty value")
    if len(set(parts)) != len(parts):
        raise SweepError(f"--vary {text!r}: a value is given twice")
    return key, parts


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its variant (the varied keys and their values, as written), seed and id."""

    variant: tuple[tuple[str, str], ...]
    seed: int
    run_id: str = field(init=False)

    def __post_init__(self) -> None:
        key = json.dumps({"variant": [list(kv) for kv in self.variant], "seed": self.seed}, sort_keys=True)
        object.__setattr__(self, "run_id", hashlib.sha256(key.encode()).hexdigest()[:16])

    @property
    def variant_name(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.variant) or "(base)"

    def overrides(self, base: Sequence[str] = ()) -> list[str]:
        """The ``--set`` overrides of this run: the base ones, the variant's, then the seed."""
        return [*base, *(f"{k}={v}" for k, v in self.variant), f"seed={self.seed}"]


def plan_runs(vary: Sequence[tuple[str, Sequence[str]]], seeds: Iterable[int]) -> list[RunSpec]:
    """The cartesian product of every ``vary`` (key, values) and the seeds, seed by seed (so that a sweep
    stopped half-way has every variant at its first seeds)."""
    keys = [k for k, _ in vary]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--vary names a key twice: {sorted(k for k in keys if keys.count(k) > 1)}")
    variants: list[tuple[tuple[str, str], ...]] = [()]
    for key, values in vary:
        variants = [(*v, (key, value)) for v in variants for value in values]
    return [RunSpec(variant, seed) for seed in seeds for variant in variants]  # seed by seed: a part is even


# ----- what a run gives back -----

#: A placed item whose bottom ends this much lower than it settled was pushed off its surface [m].
DROP_M = 0.008


class RunSummary(BaseModel):
    """A scenario run's headline figures, from its :class:`~cobot_fill.task.report.RunReport`."""

    model_config = ConfigDict(extra="forbid")

    scenario: str
    end_reason: str
    fill_ratio: float
    items_placed_robot: int
    items_in_box: int
    capacity: int
    placements: int
    placement_success: int
    placement_success_ratio: float | None
    jams: int = Field(description="placements let go on something above the floor (peg-in-hole)")
    placement_failures: dict[str, int]
    failures: dict[str, int]
    cycle_time_mean_s: float | None
    peak_place_force_n: float = Field(description="the held item's largest contact force while placing, from the "
                                                  "simulator's contacts (ground truth) [N]")
    peak_place_force_estimate_n: float | None = Field(default=None, description="... and the largest the robot's "
                                                                                "observer estimated [N]")
    torque_within_limits: bool
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float | None
    box_error_rms_m: float | None = Field(description="RMS of the injected box offsets (None: none injected)")
    placement_outcomes: list[str | None] | None = Field(
        default=None, description="each placement in order: its failure kind, None for a success")
    safety: dict[str, Any] | None = Field(
        default=None, description="the report's safety headline (runs with a human): peaks per region, the "
                                  "longest contact, reflex latencies, stops after the human left, items lost")
    items_upright: int | None = None
    items_passed_on: int | None = Field(default=None, description="items let go on the belt to carry on "
                                                                  "(additions.pass_unfit_items, "
                                                                  "pass_unpickable_items)")
    stream_items_in_box: int | None = Field(default=None, description="the conveyor's items in the box (not the "
                                                                      "human's nor those there at the start)")
    bound_items: int | None = Field(default=None, description="the geometric bound: the most of the stream a "
                                                              "packing found holds (strategy/bound.py)")
    bound_upper: int | None = Field(default=None, description="the most any packing can hold, proven")
    bound_method: str | None = Field(default=None, description="how the bound was found")
    bound_optimal: bool | None = Field(default=None, description="bound_items is proven the most")
    bound_solve_time_s: float | None = Field(default=None, description="wall time of the bound's solve [s]")
    gripper_bound_items: int | None = Field(default=None, description="the bound with the finger plates' "
                                                                      "clearance the Franka Hand needs")
    bound_per_layer: list[int] | None = Field(default=None, description="the geometric bound's items per layer")
    gripper_bound_per_layer: list[int] | None = Field(default=None, description="the gripper's bound's items per "
                                                                                "layer")
    fill_vs_bound: float | None = Field(default=None, description="stream_items_in_box / bound_items")
    fill_vs_gripper_bound: float | None = Field(default=None, description="stream_items_in_box / "
                                                                          "gripper_bound_items")
    greedy_items: int | None = Field(default=None, description="the greedy reference packer's fill of the stream "
                                                               "(our Alg. 1 on a perfect grid)")
    fill_vs_greedy: float | None = Field(default=None, description="items_in_box / greedy_items")
    compactness: float | None = Field(default=None, description="the area fraction of the floor covered")
    carton_max_position_error_m: float | None = Field(
        default=None, description="the largest settled distance of a carton from where its plan expected it "
                                  "(PlacementResult.expected_error_m; None: none)")
    carton_max_goal_error_m: float | None = Field(
        default=None, description="the largest settled distance of a carton from its goal subgrid's centre "
                                  "(PlacementResult.position_error_m, what the judge judges; None: none)")
    carton_max_yaw_error_deg: float | None = None
    slides_bounded: int | None = Field(default=None, description="placements whose slide stopped at its travel "
                                                                 "bound on some axis (additions.slide_bound)")
    layers: list[dict[str, Any]] | None = Field(default=None, description="the report's per-layer figures (a box "
                                                                          "filled in layers)")
    max_final_tilt_deg: float | None = Field(default=None, description="the largest tilt of a placed item at the end")
    dropped: int | None = Field(default=None, description="placed items whose bottom was more than 8 mm lower at "
                                                          "the end than when they settled (pushed off their surface)")
    item_places: dict[str, int] | None = Field(default=None, description="the item ledger's items by place at the end")
    items_unaccounted: int | None = Field(default=None, description="items the ledger could not account for")
    faults: dict[str, Any] | None = Field(default=None, description="the report's faults section (docs/faults.md) "
                                                                   "and the ledger's slips")

    @model_validator(mode="before")
    @classmethod
    def _renamed(cls, data: Any) -> Any:
        return upgraded_summary(data) if isinstance(data, dict) else data

    @classmethod
    def of(cls, report) -> RunSummary:
        cartons = [p for p in report.placements if p.yaw_error_deg is not None]
        drawn = report.perception_errors
        rms = (math.sqrt(statistics.fmean(e.box_dxy_m[0] ** 2 + e.box_dxy_m[1] ** 2 for e in drawn))
               if drawn else None)
        bound, gripper = report.bound, report.gripper_bound
        return cls(scenario=report.scenario, end_reason=report.end_reason, fill_ratio=report.fill_ratio,
                   items_placed_robot=report.items_placed_robot, items_in_box=report.items_in_box,
                   capacity=report.capacity, placements=len(report.placements),
                   placement_success=report.placement_success,
                   placement_success_ratio=report.placement_success_ratio,
                   jams=report.placement_failures.get(PlacementFailure.JAM, 0),
                   placement_failures=report.placement_failures,
                   failures=report.failures, cycle_time_mean_s=report.cycle_time_s.mean,
                   peak_place_force_n=report.peak_place_force_n,
                   peak_place_force_estimate_n=report.peak_place_force_estimate_n,
                   torque_within_limits=report.torque_demand.within_limits, sim_time_s=report.sim_time_s,
                   wall_time_s=report.wall_time_s, real_time_factor=report.real_time_factor, box_error_rms_m=rms,
                   placement_outcomes=[p.failure for p in report.placements],
                   safety=_safety_headline(report) if report.config.human.enabled else None,
                   items_upright=report.items_upright, items_passed_on=report.items_passed_on,
                   stream_items_in_box=report.stream_items_in_box,
                   bound_items=None if bound is None else bound.items,
                   bound_upper=None if bound is None else bound.upper_bound,
                   bound_method=None if bound is None else bound.method,
                   bound_optimal=None if bound is None else bound.optimal,
                   bound_solve_time_s=None if bound is None else bound.solve_time_s,
                   gripper_bound_items=None if gripper is None else gripper.items,
                   bound_per_layer=None if bound is None else list(bound.per_layer),
                   gripper_bound_per_layer=None if gripper is None else list(gripper.per_layer),
                   fill_vs_bound=report.fill_vs_bound, fill_vs_gripper_bound=report.fill_vs_gripper_bound,
                   greedy_items=report.greedy_items, fill_vs_greedy=report.fill_vs_greedy,
                   compactness=report.compactness,
                   carton_max_position_error_m=max((p.expected_error_m for p in cartons
                                                    if p.expected_error_m is not None), default=None),
                   carton_max_goal_error_m=max((p.position_error_m for p in cartons
                                                if p.position_error_m is not None), default=None),
                   carton_max_yaw_error_deg=max((p.yaw_error_deg for p in cartons), default=None),
                   slides_bounded=report.slides_bounded,
                   layers=[layer.model_dump(mode="json") for layer in report.layers] or None,
                   max_final_tilt_deg=max((p.final_tilt_deg for p in report.placements
                                           if p.final_tilt_deg is not None), default=None),
                   dropped=sum(p.final_bottom_m < p.settled_bottom_m - DROP_M for p in report.placements
                               if p.final_bottom_m is not None and p.settled_bottom_m is not None),
                   item_places=report.items.places, items_unaccounted=report.items.unaccounted,
                   faults={**report.faults.model_dump(mode="json"),
                           **report.items.model_dump(mode="json", include={"slips", "slips_seen", "slips_landed",
                                                                           "slips_picked_again"})})


#: Keys a summary (and its layers) had under older names: the greedy reference packer was the "ideal".
RENAMED_KEYS = {"ideal_items": "greedy_items", "fill_vs_ideal": "fill_vs_greedy"}


def upgraded_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """A run summary (a ``runs.jsonl`` record's) with its keys under today's names (:data:`RENAMED_KEYS`),
    its layers' too; a key already under its new name is kept. Figures added since stay missing (the
    summary's fields default to None)."""
    def renamed(d: dict[str, Any]) -> dict[str, Any]:
        out = dict(d)
        for old, new in RENAMED_KEYS.items():
            if old in out:
                out.setdefault(new, out.pop(old))
        return out

    out = renamed(summary)
    if isinstance(out.get("layers"), list):
        out["layers"] = [renamed(x) if isinstance(x, dict) else x for x in out["layers"]]
    return out


def _safety_headline(report) -> dict[str, Any]:
    s = report.safety
    return {"peak_transient_n": s.peak_transient_n, "peak_quasi_static_n": s.peak_quasi_static_n,
            "longest_contact_s": s.longest_contact_s, "max_reflex_latency_s": s.max_reflex_latency_s,
            "unanswered_contacts": s.unanswered_contacts, "contacts": len(s.contacts),
            "crossed": sum(c.crossed_s is not None for c in s.contacts),
            "contacts_by_activity": dict(sorted(Counter(c.robot_activity for c in s.contacts).items())),
            "stops": len(s.stops), "max_stop_after_human_left_s": s.max_stop_after_human_left_s,
            "timed_out_stops": sum(x.outcome == "timed out" for x in s.stops),
            "stopped_s": s.stopped_s, "slowed_s": s.slowed_s, "items_lost": s.items_lost,
            "human_withdrawals": s.human_withdrawals, "human_gave_up": s.human_gave_up,
            "reflexes": len(report.reflexes), "within_limits": s.within_limits}


def pooled_placements(summaries: Iterable[dict[str, Any]]) -> tuple[int, int]:
    """(placements that succeeded, placements) summed over run summaries: success pooled over runs."""
    summaries = list(summaries)
    return sum(s["placement_success"] for s in summaries), sum(s["placements"] for s in summaries)


class RunRecord(BaseModel):
    """One line of ``runs.jsonl``."""

    model_config = ConfigDict(extra="forbid")

    run_id: str
    variant: dict[str, str] = Field(description="the varied keys and their values, as given to --vary")
    seed: int
    overrides: list[str] = Field(description="every override of the run (--set, --vary, the seed)")
    ok: bool
    error: str | None = Field(description="why the run failed (None: it finished)")
    wall_s: float = Field(description="the run's wall time in its worker [s]")
    summary: dict[str, Any] | None = Field(description="the run's figures (RunSummary for a scenario run)")


# ----- where results go -----

class ResultStore:
    """``runs.jsonl``: read tolerantly, written atomically (a whole new file renamed over the old)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.records: dict[str, RunRecord] = {}
        self.dropped = 0
        """Lines of the file as found that were not whole records (a partial line from an older writer)."""
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                try:
                    record = RunRecord.model_validate_json(line)
                except ValueError:
                    self.dropped += int(bool(line.strip()))
                    continue
                self.records[record.run_id] = record
            if self.dropped:
                self._write()

    def __contains__(self, run_id: str) -> bool:
        return run_id in self.records

    def add(self, record: RunRecord) -> None:
        self.records[record.run_id] = record
        self._write()

    def _write(self) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w") as f:
            for record in self.records.values():
                f.write(record.model_dump_json() + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)


__all__ = ["ResultStore", "RunRecord", "RunSpec", "RunSummary", "SweepError", "parse_seeds", "parse_vary",
           "plan_runs", "pooled_placements", "upgraded_summary"]
