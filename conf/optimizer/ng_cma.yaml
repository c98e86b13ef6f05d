# nevergrad CMA, popsize candidates per ask (num_workers).
name: ng_cma
method: CMA
popsize: 10
