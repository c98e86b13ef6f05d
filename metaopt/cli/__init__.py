"""``python -m metaopt problem=<name> optimizer=<name> [seed=N] [budget=N] [key=value ...]``.

Hydra composes the config from ``conf/`` (shipped inside the wheel as ``metaopt/conf``).
Every plugin's constructor defaults are generated from its signature into Hydra's
ConfigStore (``signature/<group>/<name>``); the YAML files extend them and carry only
what differs, and a plugin without a YAML file gets the generated config as it is.
Before Hydra starts, the command line is read with Hydra's own override parser and
checked against the config tree (config-group options, settings, plugin parameters, in
an experiment's sweep too), so a mistake is one clear line with the closest matches,
not a traceback; the configs of ``--config-dir DIR`` and ``hydra.searchpath`` are checked as
metaopt's own. ``experiment=NAME`` needs no ``+`` (a group the defaults list lacks is appended), a
sweep experiment (``hydra.mode: MULTIRUN``) no ``-m``. ``--help`` and ``--version`` are metaopt's
(Hydra's help: ``--hydra-help``); Hydra's shell completion works for ``python -m metaopt`` too.
``python -m metaopt list`` lists every registered problem and optimiser, their config variants and the
experiments; ``check module:Class`` runs the conformance checks on a plugin, ``new-optimizer NAME`` writes one.

The package, by concern (each module imports only those above it in this list):

* :mod:`.hydra_door`: every use of Hydra's non-public API, checked when imported;
* :mod:`.overrides`: Hydra's override grammar as the checks read it;
* :mod:`.generated`: the plugins' configs generated from their signatures;
* :mod:`.task`: Hydra's task function, one job;
* :mod:`.app`: the Hydra app that composes, runs and sweeps;
* :mod:`.command_line`, :mod:`.check`: the argument check;
* :mod:`.help`, :mod:`.completion`: ``--help``, ``list``, shell completion (:mod:`.completion_cache`: its
  fast path, standard library only);
* :mod:`.plugin`: ``check`` and ``new-optimizer``, for plugin authors;
* :mod:`.run`: the entry point, :func:`main`.
"""

from metaopt.cli.run import main

__all__ = ["main"]
