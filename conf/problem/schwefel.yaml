# Schwefel 2.26 on [-500, 500]^d, walled outside its domain, seeded shift (problems/functions)
name: schwefel
dim: 10
instance: 1
shift: true
rotate: false
lower: null
upper: null
