# nevergrad TwoPointsDE, popsize candidates per ask (num_workers).
name: ng_de
method: TwoPointsDE
popsize: 30
