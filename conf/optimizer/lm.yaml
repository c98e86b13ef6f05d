# Levenberg-Marquardt (scipy least_squares) on the problem's residuals; batched Jacobian, random restarts until the budget ends.
name: lm
method: trf
ftol: 1.0e-10
xtol: 1.0e-10
gtol: 1.0e-10
max_nfev: null
diff_step: 1.0e-07
restarts: true
