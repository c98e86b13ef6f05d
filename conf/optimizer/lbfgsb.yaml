# scipy L-BFGS-B with a batched forward-difference gradient (d + 1 points per ask), random restarts.
name: lbfgsb
maxcor: 10
ftol: 2.220446049250313e-09
gtol: 1.0e-05
maxls: 20
fd_step: 1.4901161193847656e-08
restarts: true
