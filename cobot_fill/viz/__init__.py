"""rerun recordings of a run (used by all layers, imports none of them).

:class:`RunRecorder` knows rerun and the entity layout (and the blueprint a recording opens with); what to
log and when is wired in :mod:`cobot_fill.task.recording`. :mod:`cobot_fill.viz.reader` reads a recording
back; ``tools/plot_run.py`` turns one into the paper's Fig. 9 traces (and Fig. 11's grids).
"""

from cobot_fill.viz.reader import (
    read_blueprint_views,
    read_images,
    read_rows,
    read_series,
    read_states,
    state_intervals,
)
from cobot_fill.viz.recorder import ENTITIES, PHASE_COLORS, RunRecorder, blueprint

__all__ = ["ENTITIES", "PHASE_COLORS", "RunRecorder", "blueprint", "read_blueprint_views", "read_images", "read_rows",
           "read_series", "read_states", "state_intervals"]
