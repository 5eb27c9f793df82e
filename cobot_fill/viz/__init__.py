"""rerun recordings of a run (BRIEF section 2: used by all layers, imports none of them).

:class:`RunRecorder` knows rerun and the entity layout; what to log and when is wired in
:mod:`cobot_fill.task.recording`. ``tools/plot_run.py`` turns a recording into the paper's Fig. 9 traces.
"""

from cobot_fill.viz.recorder import ENTITIES, RunRecorder, read_series

__all__ = ["ENTITIES", "RunRecorder", "read_series"]
