# COCO's bbob suite via cocoex (pip install "metaopt[coco]"): function 1-24, instance (1-15 standard), dim 2/3/5/10/20/40;
# COCO's data of each job in <job dir>/coco, post-processed with python -m metaopt.coco <sweep dir> (problems/bbob.py)
defaults:
  - /signature/problem/bbob@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: bbob
