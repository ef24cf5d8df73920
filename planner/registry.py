"""Planners by name, built-in and plug-in.

Built-in:

``aif``          the paper's method (:class:`uavsim.planner.aif.AifPlanner`, argmin F in the
                 footprint), with the likelihood the scenario chooses;
``aif-literal``  the same on a map with the paper's literal eq. (22) likelihood, whatever
                 the scenario says (so sweeps can compare both by planner name);
``lawnmower``, ``random``, ``greedy``
                 baselines, :mod:`uavsim.planner.baselines`;
``efe``          our expected-free-energy variant, :mod:`uavsim.planner.efe`;
``cyclic``, ``partition``, ``frontier``
                 patrolling baselines, :mod:`uavsim.planner.patrol`;
``decay-coverage``, ``ergodic``, ``importance``
                 planners of the literature: :mod:`uavsim.planner.decay_coverage`
                 (Hubel et al. 2008), :mod:`uavsim.planner.ergodic` (Mathew and Mezic
                 2011), :mod:`uavsim.planner.importance` (Ramasamy and Ghose 2016).
``learned``      a policy trained with ``uavsim train``, :mod:`uavsim.planner.learned`.

Another package adds a planner by declaring an entry point in the group
``uavsim.planners`` (``name = "package.module:Factory"``), or code does it with
:func:`register_planner`. A factory is any callable that takes the planner's options as
keyword arguments and returns an object implementing :class:`uavsim.planner.protocol.Planner`
(a class whose ``__init__`` takes the options is one). If it has an attribute
``Options`` (or is registered with ``options=``) that is a dataclass, a scenario's
``[planner.options]`` table is validated once, by building that dataclass
(:func:`uavsim.models.options.from_mapping`), the resolved scenario lists every option
with its default, and the factory is called with the validated instance as its one
argument (``factory(options)``); otherwise the table is checked against the factory's
keyword parameters and the factory is called with them (``factory(**options)``).

Pure Python; no PyBullet.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from uavsim.models.options import NoOptions, from_mapping, to_mapping
from uavsim.models.registry import Registry, UnknownNameError

__all__ = [
    "PLANNERS",
    "NoOptions",
    "PlannerFactory",
    "UnknownNameError",
    "make_planner",
    "planner_summary",
    "register_planner",
    "resolve_planner_options",
]

#: The entry-point group other distributions declare planners in.
ENTRY_POINT_GROUP = "uavsim.planners"


@dataclass(frozen=True)
class PlannerFactory:
    """How to build a planner."""

    #: ``make(**options) -> Planner``.
    make: Callable[..., Any]
    #: A dataclass of the options (validation and defaults), or ``None``: options are checked
    #: against the keyword parameters of ``make``.
    options: type | None = None


def _factory_of(obj: Any) -> PlannerFactory:
    """A :class:`PlannerFactory` from what an entry point or a caller gives."""
    if isinstance(obj, PlannerFactory):
        return obj
    if not callable(obj):
        raise TypeError(f"a planner factory must be callable, got {type(obj).__name__}")
    options = getattr(obj, "Options", None)
    is_options_class = isinstance(options, type) and dataclasses.is_dataclass(options)
    return PlannerFactory(obj, options if is_options_class else None)


#: name -> planner factory
PLANNERS: Registry[PlannerFactory] = Registry("planner", ENTRY_POINT_GROUP, _factory_of)


def register_planner(
    name: str,
    factory: Callable[..., Any],
    *,
    summary: str = "",
    options: type | None = None,
    replace: bool = False,
) -> None:
    """Make ``name`` usable as ``planner.name`` in scenarios, ``--planner`` and sweeps.

    Parameters
    ----------
    name : str
        The planner's name.
    factory : callable
        ``factory(**options) -> Planner`` (e.g. the planner class); with an options
        dataclass (``options``, or the factory's ``Options``) it is called as
        ``factory(instance)``, the validated instance its one argument.
    summary : str
        One line for ``uavsim list`` (default: the first line of the factory's
        docstring).
    options : type, optional
        A dataclass of the options (default: the factory's ``Options`` attribute, if a
        dataclass).
    replace : bool
        Replace an existing registration of ``name``.
    """
    made = _factory_of(factory)
    if options is not None:
        if not dataclasses.is_dataclass(options):
            raise TypeError("options: must be a dataclass type")
        made = PlannerFactory(made.make, options)
    PLANNERS.register(name, made, summary=summary, replace=replace)


def planner_summary(name: str) -> str:
    """One line about the planner ``name`` (its registration's, or its docstring's)."""
    entry = PLANNERS.entry(name)
    if entry.summary:
        return entry.summary
    doc = inspect.getdoc(entry.value.make) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def _keyword_names(make: Callable[..., Any]) -> tuple[set[str], bool]:
    """Keyword parameters of ``make`` and whether it takes ``**kwargs``."""
    try:
        signature = inspect.signature(make)
    except (TypeError, ValueError):  # a builtin without a signature: accept anything
        return set(), True
    names, var = set(), False
    for p in signature.parameters.values():
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            var = True
        elif p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY):
            names.add(p.name)
    return names, var


def resolve_planner_options(name: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Check a planner's options and fill in their defaults.

    Parameters
    ----------
    name : str
        A registered planner name.
    options : mapping or None
        The ``[planner.options]`` table.

    Returns
    -------
    dict
        With an options dataclass: every option, defaults filled in (tuples as lists);
        otherwise the options as given, after building one planner with them (so that
        the factory's own checks run).

    Raises
    ------
    UnknownNameError
        For an unknown planner name.
    ValueError
        An unknown option or a bad value, the option named first
        (``"n_headings: must be an integer >= 2, got 1"``).
    """
    factory = PLANNERS.get(name)
    given = dict(options or {})
    if factory.options is not None:
        return to_mapping(from_mapping(factory.options, given, owner=f"planner {name!r}"))
    _check_keywords(name, factory, given)
    # no options dataclass: the factory itself checks the values (by building one)
    factory.make(**given)
    return given


def _check_keywords(name: str, factory: PlannerFactory, given: Mapping[str, Any]) -> None:
    """Options a factory without an options dataclass does not take, named first."""
    names, var = _keyword_names(factory.make)
    if not var:
        unknown = sorted(set(given) - names)
        if unknown:
            known = ", ".join(sorted(names)) or "none"
            raise ValueError(f"{unknown[0]}: unknown option of planner {name!r} (known: {known})")


def make_planner(name: str, options: Mapping[str, Any] | None = None) -> Any:
    """A new planner registered under ``name``, built with ``options``.

    With an options dataclass the table is validated once (here) and the factory gets
    the instance; without, the factory gets the keywords (and checks them itself).

    Raises
    ------
    UnknownNameError
        For an unknown name (the message lists the known ones).
    ValueError
        For a bad option (the option named first).
    """
    factory = PLANNERS.get(name)
    given = dict(options or {})
    if factory.options is not None:
        return factory.make(from_mapping(factory.options, given, owner=f"planner {name!r}"))
    _check_keywords(name, factory, given)
    return factory.make(**given)


def _builtins() -> None:
    from uavsim.planner.aif import AifOptions, AifPlanner
    from uavsim.planner.baselines import (
        GreedyOptions,
        GreedyPlanner,
        LawnmowerPlanner,
        RandomPlanner,
    )
    from uavsim.planner.decay_coverage import DecayCoverageOptions, DecayCoveragePlanner
    from uavsim.planner.efe import EfeOptions, EfePlanner
    from uavsim.planner.ergodic import ErgodicOptions, ErgodicPlanner
    from uavsim.planner.evidence_map import Likelihood
    from uavsim.planner.importance import ImportanceOptions, ImportancePlanner
    from uavsim.planner.learned import LearnedOptions, LearnedPlanner
    from uavsim.planner.patrol import (
        CyclicPatrolPlanner,
        FrontierOptions,
        FrontierPlanner,
        PartitionPatrolPlanner,
        PatrolOptions,
    )

    def literal(options: AifOptions) -> AifPlanner:
        return AifPlanner(options, likelihood=Likelihood.LITERAL)

    table: tuple[tuple[str, PlannerFactory, str], ...] = (
        (
            "aif",
            PlannerFactory(AifPlanner, AifOptions),
            "the paper: one step toward argmin F in the footprint",
        ),
        (
            "aif-literal",
            PlannerFactory(literal, AifOptions),
            "the paper with its literal eq. (22) likelihood",
        ),
        (
            "lawnmower",
            PlannerFactory(LawnmowerPlanner, NoOptions),
            "boustrophedon lanes, a tile per agent",
        ),
        ("random", PlannerFactory(RandomPlanner, NoOptions), "uniform random goal points"),
        (
            "greedy",
            PlannerFactory(GreedyPlanner, GreedyOptions),
            "toward the highest Dempster-Shafer uncertainty within reach",
        ),
        (
            "efe",
            PlannerFactory(EfePlanner, EfeOptions),
            "expected free energy over candidate moves, with forgetting",
        ),
        (
            "cyclic",
            PlannerFactory(CyclicPatrolPlanner, PatrolOptions),
            "one closed tour through the footprint lattice, agents evenly spaced on it",
        ),
        (
            "partition",
            PlannerFactory(PartitionPatrolPlanner, PatrolOptions),
            "a tile per agent, each patrolling a closed lattice tour of its own",
        ),
        (
            "frontier",
            PlannerFactory(FrontierPlanner, FrontierOptions),
            "toward the most unseen or long-unseen land per distance",
        ),
        (
            "decay-coverage",
            PlannerFactory(DecayCoveragePlanner, DecayCoverageOptions),
            "gradient of a decaying-information coverage error (Hubel et al. 2008)",
        ),
        (
            "ergodic",
            PlannerFactory(ErgodicPlanner, ErgodicOptions),
            "spectral multiscale coverage (Mathew and Mezic 2011)",
        ),
        (
            "importance",
            PlannerFactory(ImportancePlanner, ImportanceOptions),
            "grid points drawn by learned importance x idle time (Ramasamy and Ghose 2016)",
        ),
        (
            "learned",
            PlannerFactory(LearnedPlanner, LearnedOptions),
            "a patrol policy trained by uavsim train (PPO), flown in numpy",
        ),
    )
    for name, factory, summary in table:
        PLANNERS.register(name, factory, summary=summary, source="built-in")


_builtins()
