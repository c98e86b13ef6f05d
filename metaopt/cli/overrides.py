"""Hydra's override grammar as metaopt's checks read it: parsing, the values an override sets,
Hydra's errors as one line, and the launcher and sweeper values checked before a sweep starts."""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

from metaopt.errors import MetaoptError
from metaopt.registry import did_you_mean

if TYPE_CHECKING:
    from hydra.core.config_loader import ConfigLoader
    from hydra.core.override_parser.types import Override


def one_line(exc: Exception) -> str:
    """A Hydra error message on one line (its config search path left out)."""
    text = str(exc).split("\nConfig search path:")[0]
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())


def hydra_error(exc: Exception) -> MetaoptError:
    """A Hydra composition error as one line; a missing config names the closest options."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.options and exc.missing_cfg_file:
        name = exc.missing_cfg_file.rpartition("/")[2]
        first = str(exc).split("\n")[0]
        return MetaoptError(f"{first}.{did_you_mean(name, exc.options)} Available: {', '.join(exc.options)}")
    return MetaoptError(one_line(exc))


def parse_overrides(strings: list[str], loader: ConfigLoader | None = None) -> list[Override]:
    """Hydra's own parser of its override grammar; a grammar error is a one-line :class:`MetaoptError`.

    With a ``loader``, ``glob(...)`` sweeps can be expanded against the config groups.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    try:
        return OverridesParser.create(config_loader=loader).parse_overrides(strings)
    except OverrideParseException as exc:
        raise MetaoptError(one_line(exc)) from None


def quoted_text(value: Any) -> str:
    from hydra.core.override_parser.types import QuotedString

    return value.text if isinstance(value, QuotedString) else str(value)


def override_options(o: Override) -> list[str]:
    """The values an override sets: one, or each of a discrete sweep (``a,b``, ``choice``, ``range``, ``glob``)."""
    if o.is_delete() or o.value_type is None:
        return []
    if o.is_discrete_sweep():
        return [str(v) for v in o.sweep_iterator(transformer=quoted_text)]
    if o.is_sweep_override():  # interval(...): for an optimizing sweeper to sample, no list of values
        return []
    return [quoted_text(o.value())]


def override_key(o: Override) -> str:
    """What an override sets; a later override of the same key replaces it, as in Hydra's sweeper."""
    return o.key_or_group if o.package is None else f"{o.key_or_group}@{o.package}"


SEARCH_KEYS = ("hydra.searchpath", "hydra.mode")  # hydra settings that change what composes, and how


def group_options(repo: Any, group: str) -> list[str]:
    """The configs of ``group`` in ``repo`` (YAML files and stored configs); [] for no group."""
    from hydra.core.object_type import ObjectType

    return list(repo.get_group_options(group, ObjectType.CONFIG))


def override_values(o: Override) -> list[Any]:
    """The typed values an override sets (each of a discrete sweep); [] for an interval."""
    if o.is_discrete_sweep():
        try:
            return list(o.sweep_iterator())
        except ValueError as exc:  # range(0,10,0)
            raise MetaoptError(
                f"{o.input_line}: {exc}; give a range with a non-zero step, e.g. range(0,10,1)"
            ) from None
    if o.is_sweep_override():
        return []
    return [o.value()]


# the number of trials of an optimizing sweeper (optuna's, nevergrad's)
SWEEPER_TRIALS = ("hydra.sweeper.n_trials", "hydra.sweeper.budget")


def check_trials(key: str, value: Any) -> None:
    if value is None or (isinstance(value, str) and "${" in value):
        return
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise MetaoptError(f"{key} must be a positive integer (the trials the sweeper runs), got {value!r}")


def check_batch_size(value: Any) -> None:
    if value is None or (isinstance(value, str) and "${" in value):
        return
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise MetaoptError(
            f"hydra.sweeper.max_batch_size must be a positive integer or null (jobs per batch), got {value!r}"
        )


_UNIT = re.compile(r"^([A-Za-z_][\w.]*=)([A-Za-z]+(?:/[A-Za-z]+)*\^\d+)$")


def quote_units(args: list[str]) -> list[str]:
    """``problem.acc_units=m/s^2`` as ``problem.acc_units='m/s^2'``: a unit the README lists, whose ``^`` Hydra's
    override lexer refuses unquoted."""
    return [f"{m.group(1)}'{m.group(2)}'" if (m := _UNIT.match(a)) else a for a in args]


def check_n_jobs(n_jobs: Any) -> None:
    if isinstance(n_jobs, str) and "${" in n_jobs:
        return
    if not isinstance(n_jobs, int) or isinstance(n_jobs, bool) or n_jobs == 0:
        raise MetaoptError(
            f"hydra.launcher.n_jobs must be a non-zero integer (jobs in parallel; -1: one per core), got {n_jobs!r}"
        )
