# Ackley on [-32.768, 32.768]^d, seeded shift of the optimum (problems/functions)
name: ackley
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
