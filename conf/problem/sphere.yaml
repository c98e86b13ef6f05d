# Sphere sum z_i^2 on [-5.12, 5.12]^d, seeded shift of the optimum (problems/functions)
name: sphere
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
