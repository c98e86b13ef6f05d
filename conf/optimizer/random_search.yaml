# Uniform random search in the box: the floor every optimiser must beat.
name: random_search
popsize: 50
