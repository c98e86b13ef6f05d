# nevergrad PSO, popsize candidates per ask (num_workers).
name: ng_pso
method: PSO
popsize: 40
