# nevergrad NGOpt (algorithm selector), popsize candidates per ask (num_workers).
name: ng_ngopt
method: NGOpt
popsize: 10
