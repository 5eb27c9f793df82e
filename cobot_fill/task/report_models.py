"""Parts of the run report shared by its sections (``task/report.py``, ``task/safety_judge.py``)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from cobot_fill.control.torque_demand import TorqueDemand


class ReportModel(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class TorqueDemandReport(ReportModel):
    """The impedance law's torque before saturation against Franka's limits, over the whole run."""

    peak_ratio: list[float] = Field(description="largest |tau_law| / tau_max per joint (above 1: over the limit)")
    ticks_over_limit: int = Field(description="ticks where some joint's |tau_law| exceeded its limit")
    peak_rate_ratio: list[float] = Field(description="largest |tau_law - tau_cmd(previous tick)| / (rate limit x "
                                                     "dt) per joint (above 1: the rate limiter acted)")
    ticks_over_rate_limit: int = Field(description="ticks where some joint's change exceeded the rate limit")
    rate_limit_nm_per_s: float
    ticks: int
    within_limits: bool = Field(description="no tick over either limit")


def torque_demand_of(demand: TorqueDemand, rate_limit_nm_per_s: float) -> TorqueDemandReport:
    return TorqueDemandReport(peak_ratio=[float(v) for v in demand.peak_ratio],
                              ticks_over_limit=demand.ticks_over_limit,
                              peak_rate_ratio=[float(v) for v in demand.peak_rate_ratio],
                              ticks_over_rate_limit=demand.ticks_over_rate_limit,
                              rate_limit_nm_per_s=rate_limit_nm_per_s, ticks=demand.ticks,
                              within_limits=demand.within_limits)


__all__ = ["ReportModel", "TorqueDemandReport", "torque_demand_of"]
