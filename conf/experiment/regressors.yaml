# @package _global_
# Every built-in regressor on the same demonstrations:   lfd -m +experiment=regressors
hydra:
  sweeper:
    params:
      regressor: gmr,baseline,promp,dmp
