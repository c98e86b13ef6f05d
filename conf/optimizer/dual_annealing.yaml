# scipy dual_annealing with its local search, restarted when it returns.
name: dual_annealing
maxiter: 1000
initial_temp: 5230.0
restart_temp_ratio: 2.0e-05
visit: 2.62
accept: -5.0
no_local_search: false
restarts: true
