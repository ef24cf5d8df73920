"""The active-inference route planner (paper Sections 4-8), pure numpy.

Public functions (stable names, SPEC.md "Public planner API"): :func:`diffuse`,
:func:`fuse_positive`, :func:`fuse_negative`, :func:`pignistic`, :func:`bayes_update`,
:func:`free_energy`; and the stateful :class:`ActiveInferencePlanner`.
"""

from __future__ import annotations

from planner.aif import (
    ActiveInferencePlanner,
    AgentObservation,
    Likelihood,
    PlannerParams,
    TickResult,
    WaypointSource,
    deconflict,
)
from planner.evidence import diffuse, fuse_negative, fuse_positive, pignistic
from planner.generative import PROB_CLIP, bayes_update, free_energy, kl_term, surprisal

__all__ = [
    "PROB_CLIP",
    "ActiveInferencePlanner",
    "AgentObservation",
    "Likelihood",
    "PlannerParams",
    "TickResult",
    "WaypointSource",
    "bayes_update",
    "deconflict",
    "diffuse",
    "free_energy",
    "fuse_negative",
    "fuse_positive",
    "kl_term",
    "pignistic",
    "surprisal",
]
