# Styblinski-Tang on [-5, 5]^d, seeded shift of the optimum (problems/functions)
name: styblinski_tang
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
