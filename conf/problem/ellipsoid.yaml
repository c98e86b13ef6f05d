# Separable ellipsoid, condition 1e6 (BBOB f2), on [-5, 5]^d, seeded shift (problems/functions)
name: ellipsoid
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
