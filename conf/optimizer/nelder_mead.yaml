# scipy Nelder-Mead in the box, restarted from a random point when it converges.
name: nelder_mead
xatol: 0.0001
fatol: 0.0001
adaptive: false
restarts: true
