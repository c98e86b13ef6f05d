# Human Opinion Dynamics of the seed paper (Eq. 21-23); topology lattice = the authors' CODO.m (needs popsize 49).
name: hod
popsize: 50
strength: 0.1
topology: full
radius: 2
fitness_scale: raw
