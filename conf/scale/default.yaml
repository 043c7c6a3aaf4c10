# @package _global_
# Every size as its model's default (see conf/scale/smoke.yaml and paper.yaml for the presets).
