"""Issue 18: hostile values for every registered setting and every plugin parameter (property-style).

For each top-level setting (:func:`metaopt.config_types.setting_types`) and each parameter of each
registered problem and optimizer (their constructors' signatures), hypothesis draws values from a
pool of hostile ones (nan, inf, huge, negative, zero, empty, wrong types, interpolations, unicode) and
checks the invariant the command line relies on: the job's config check and the plugin's constructor
either accept the value or refuse it with a :class:`MetaoptError` of one line (the command line's
``error: ...``, exit 2); never another exception (a traceback, or a failed run for bad input).
Seeded (``derandomize=True``) with a small budget per parameter so that the suite stays fast.
"""

from __future__ import annotations

import math
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metaopt.config_types import conforms, plugin_types, setting_types
from metaopt.errors import MetaoptError
from metaopt.registry import get_optimizer, get_problem, optimizers, problems

HOSTILE = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-320, -0.0, 0, -1, 2**63, -(2**63), 2.5]),
    st.sampled_from(["", "abc", "nan", "-1", "${oops}", "é", " ", "m/s^2", "null", "[1,2]", "\x00"]),
    st.sampled_from([None, True, False, [], {}, [math.nan], [1, "a"], {"a": 1}]),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
)
FAST = settings(max_examples=12, derandomize=True, deadline=None, suppress_health_check=list(HealthCheck))
SKIP = ("imu", "fault", "paper", "cec", "test_")  # recordings or large data: their own catalogues
# (test_bad_inputs); test_*: the suite's own fixture plugins, registered by other test modules


def _one_line(exc: MetaoptError) -> None:
    text = str(exc)
    assert text and "\n" not in text.strip() and "Traceback" not in text, text


def _plugins() -> list[tuple[str, str, str]]:
    problems.load_plugins()
    optimizers.load_plugins()
    out = []
    for group, registry in (("problem", problems), ("optimizer", optimizers)):
        for name in registry.names():
            if name.startswith(SKIP):
                continue
            found = plugin_types(group, name)
            out += [(group, name, p) for p in (found[1] if found else {})]
    return out


BASE = {"problem": {"name": "sphere", "dim": 2}, "optimizer": {"name": "random_search"}, "seed": 0, "budget": 50}


@pytest.mark.parametrize("setting", sorted(setting_types()))
def test_a_hostile_value_of_a_setting_is_accepted_or_refused_in_one_line(setting):
    from metaopt.tuning import check_job

    @FAST
    @given(HOSTILE)
    def check(value):
        try:
            check_job({**BASE, setting: value})
        except MetaoptError as exc:
            _one_line(exc)

    check()


@pytest.mark.parametrize(("group", "name", "param"), _plugins(), ids=lambda v: str(v))
def test_a_hostile_value_of_a_plugin_parameter_is_accepted_or_refused_in_one_line(group, name, param):
    from metaopt.config_types import check_plugin_values

    types = plugin_types(group, name)
    assert types is not None
    get = get_problem if group == "problem" else get_optimizer

    @FAST
    @given(HOSTILE)
    def check(value):
        try:
            check_plugin_values(group, {"name": name, param: value})
            if conforms(value, types[1][param]) and not (isinstance(value, str) and "${" in value):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    get(name, **{param: value})
        except MetaoptError as exc:
            _one_line(exc)

    check()
