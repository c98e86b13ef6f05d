# Griewank on [-600, 600]^d, seeded shift of the optimum (problems/functions)
name: griewank
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
