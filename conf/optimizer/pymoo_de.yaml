# pymoo DE via pymoo's ask/tell; variant DE/<selection>/<n_diffs>/<crossover>.
name: pymoo_de
popsize: 100
variant: DE/best/1/bin
F: 0.5
CR: 0.2
dither: vector
jitter: false
