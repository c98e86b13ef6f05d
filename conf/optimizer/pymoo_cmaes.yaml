# pymoo CMA-ES (pycma) via pymoo's ask/tell; popsize null = 4 + 3 ln d; restarts > 0 = IPOP (bipop: BIPOP).
name: pymoo_cmaes
popsize: null
sigma: 0.1
restarts: 0
incpopsize: 2
bipop: false
tolfun: 1.0e-11
tolx: 1.0e-11
