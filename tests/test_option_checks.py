"""The option checks of ``uavsim.models.options``: one wording for every bound."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from uavsim.envs.observations import ObservationParams
from uavsim.envs.training import TrainingConfig
from uavsim.models.options import check_bounds, check_choice
from uavsim.planner.importance import ImportanceOptions
from uavsim.planner.policy_obs import PolicyObsParams
from uavsim.scenario.reference import attribute_docs, field_comments


@dataclass(frozen=True)
class _Table:
    #: A length [m].
    length_m: float = 1.0
    #: A count [-],
    #: on two lines.
    count: int = 1
    mode: str = "a"


@pytest.mark.parametrize(
    ("rule", "value", "message"),
    [
        ("> 0", 0.0, "length_m: must be > 0, got 0.0"),
        ("> 0", math.nan, "length_m: must be > 0, got nan"),
        (">= 1", 0.5, "length_m: must be >= 1, got 0.5"),
        ("< 2", 2.0, "length_m: must be < 2, got 2.0"),
        ("<= 2", 2.5, "length_m: must be <= 2, got 2.5"),
        ("finite > 0", math.inf, "length_m: must be a finite number > 0, got inf"),
        ("finite >= 0", -1.0, "length_m: must be a finite number >= 0, got -1.0"),
    ],
)
def test_a_value_outside_its_bound_is_named_with_the_bound(rule, value, message) -> None:
    with pytest.raises(ValueError) as caught:
        check_bounds(_Table(length_m=value), length_m=rule)
    assert str(caught.value) == message


def test_values_on_the_allowed_side_pass_and_infinity_passes_without_finite() -> None:
    check_bounds(_Table(length_m=0.0), length_m=">= 0")
    check_bounds(_Table(length_m=2.0), length_m="<= 2")
    check_bounds(_Table(length_m=math.inf), length_m="> 0")
    check_bounds(_Table(length_m=1e300), length_m="finite > 0")


def test_the_first_failing_field_in_the_order_given_is_named() -> None:
    table = _Table(length_m=-1.0, count=0)
    with pytest.raises(ValueError, match=r"^count: must be >= 1"):
        check_bounds(table, count=">= 1", length_m="> 0")
    with pytest.raises(ValueError, match=r"^length_m: must be > 0"):
        check_bounds(table, length_m="> 0", count=">= 1")


def test_a_name_outside_its_choices_is_listed_with_them() -> None:
    check_choice(_Table(mode="b"), "mode", ("a", "b"))
    with pytest.raises(ValueError) as caught:
        check_choice(_Table(mode="c"), "mode", ("a", "b"))
    assert str(caught.value) == "mode: must be one of a, b, got 'c'"


def test_field_comments_are_the_docs_of_the_fields_below_them() -> None:
    assert field_comments(_Table) == {
        "length_m": "A length [m].",
        "count": "A count [-], on two lines.",
    }
    assert attribute_docs(_Table) == field_comments(_Table)  # no Attributes section


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: PolicyObsParams(stale_s=math.inf), "stale_s"),
        (lambda: TrainingConfig(cell_m=math.inf), "cell_m"),
        (lambda: ObservationParams(window_m=math.inf), "window_m"),
        (lambda: ImportanceOptions(spacing_factor=math.inf), "spacing_factor"),
    ],
)
def test_an_infinite_length_is_refused_in_words_that_say_so(build, message) -> None:
    # these checks refused infinity before as well, but their message read "> 0"
    with pytest.raises(ValueError) as caught:
        build()
    assert str(caught.value) == f"{message}: must be a finite number > 0, got inf"
