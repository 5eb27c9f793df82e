"""The scripted human co-worker (``docs/human.md``): a body that gives way (:mod:`.body`), what he knows
of the box (:mod:`.queries`), and the agent that works through the scenario's actions (:mod:`.agent`)."""

from cobot_fill.sim.human.agent import HumanAgent, HumanEvent
from cobot_fill.sim.human.body import FOREARM, HAND, REGIONS, BodyRegion, ContactEpisode

__all__ = ["FOREARM", "HAND", "REGIONS", "BodyRegion", "ContactEpisode", "HumanAgent", "HumanEvent"]
