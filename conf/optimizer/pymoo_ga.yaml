# pymoo GA (tournament, SBX, polynomial mutation) via pymoo's ask/tell; n_offsprings null = popsize.
name: pymoo_ga
popsize: 100
n_offsprings: null
eliminate_duplicates: true
