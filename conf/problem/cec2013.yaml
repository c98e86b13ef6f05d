# CEC-2013 F1-F28 on [-100, 100]^dim via opfunu (problems/cec2013.py); dim in 2, 5, 10, 20, ..., 100
name: cec2013
function: 1
dim: 10
vectorised: true
