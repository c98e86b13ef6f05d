# Rosenbrock on [-5, 10]^d, dim >= 2, seeded shift of the optimum (problems/functions)
name: rosenbrock
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
