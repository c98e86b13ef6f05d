# pymoo CMA-ES (pycma) via pymoo's ask/tell; popsize null = 4 + 3 ln d; restarts > 0 = IPOP (bipop: BIPOP).
defaults:
  - /signature/optimizer/pymoo_cmaes@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pymoo_cmaes
