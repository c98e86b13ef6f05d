# Rastrigin on [-5.12, 5.12]^d, seeded shift of the optimum (problems/functions)
name: rastrigin
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
