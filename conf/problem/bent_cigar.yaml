# Bent cigar (BBOB f12) on [-5, 5]^d, seeded shift of the optimum (problems/functions)
name: bent_cigar
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
