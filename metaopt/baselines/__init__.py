"""Baseline optimisers from pyswarms, nevergrad, pymoo and scipy behind the project's interface.

Importing this package registers them all and is cheap: the libraries themselves are
imported on first use, inside ``setup``. Registry names:

* pyswarms: ``pyswarms_gbest``, ``pyswarms_lbest``
* nevergrad: ``ng`` (any registry name), ``ng_cma``, ``ng_de``, ``ng_pso``, ``ng_oneplusone``, ``ng_ngopt``
* pymoo: ``pymoo_ga``, ``pymoo_de``, ``pymoo_pso``, ``pymoo_cmaes``
* pycma: ``cma`` (Hansen's reference CMA-ES)
* scipy: ``nelder_mead``, ``lbfgsb``, ``scipy_de``, ``dual_annealing``
"""

from metaopt.baselines import _nevergrad, _pycma, _pymoo, _pyswarms, _scipy

__all__ = ["_nevergrad", "_pycma", "_pymoo", "_pyswarms", "_scipy"]
