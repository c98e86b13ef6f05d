# nevergrad OnePlusOne (1+1 ES, one-fifth rule); popsize 1 = sequential.
name: ng_oneplusone
method: OnePlusOne
popsize: 1
