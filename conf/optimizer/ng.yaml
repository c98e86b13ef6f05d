# Any nevergrad optimizer: method is a name of nevergrad.optimizers.registry; popsize candidates per ask (num_workers).
name: ng
method: NGOpt
popsize: 10
