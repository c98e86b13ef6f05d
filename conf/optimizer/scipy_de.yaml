# scipy differential_evolution, one generation per ask (popsize is scipy's multiplier: popsize * d points).
name: scipy_de
strategy: best1bin
popsize: 15
mutation: [0.5, 1.0]
recombination: 0.7
tol: 0.01
atol: 0.0
maxiter: 1000
init: latinhypercube
polish: false
restarts: true
