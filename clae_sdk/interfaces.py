"""The public interfaces a plugin author implements, in one import.

``from clae_sdk.interfaces import Behavior, EditForm, hookimpl, ...``
"""

from clae_sdk.behavior import Behavior
from clae_sdk.edits import EditForm, EditTarget, LatentEditForm
from clae_sdk.hookspecs import hookimpl
from clae_sdk.intervention import InterventionPoint
from clae_sdk.policies.base import Policy
from clae_sdk.probe import ColumnMetric, ProbeMetric
from clae_sdk.rewards import GoalShare, RewardTerm, start_distance
from clae_sdk.sae.base import SAEBasis, SAEConfig
from clae_sdk.sim.scenario import Scenario

__all__ = [
    "Behavior",
    "ColumnMetric",
    "EditForm",
    "EditTarget",
    "GoalShare",
    "InterventionPoint",
    "LatentEditForm",
    "Policy",
    "ProbeMetric",
    "RewardTerm",
    "SAEBasis",
    "SAEConfig",
    "Scenario",
    "hookimpl",
    "start_distance",
]
