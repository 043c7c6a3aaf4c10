# @package _global_
# Generalisation to new situations: demonstrations whose held part's start and fixed part vary (8 trials,
# markers on the box: markers=box), then replays where every trial draws its own situation at one level -- the
# held part's start moved by held_mm in a random direction and turned by +-held_yaw_deg -- observed by the
# mocap, the reference regenerated (tpgmm) or kept (gmr) or moved with the held part (oracle), PMP
# re-solved at the fixed base (lfd.sim.situations). 45 jobs (5 x 3 levels x 3 regressors):
#   lfd -m hydra/launcher=parallel +experiment=generalisation
#   python -m lfd.studies.generalisation multirun/<date>/<time>     (table and figure per level)
# The fixed part (box_in_box: the receptacle) moved on the table instead (9 jobs):
#   lfd -m +experiment=generalisation replay.situations.held_mm=0 replay.situations.held_yaw_deg=0 \
#       replay.situations.fixed_mm=0,50,100
# Levels beyond task.held_spread / fixed_spread are extrapolation (each trial says which).
# The trial's own displacement (replay.displacement) is unobserved; replay.situations.observe_displacement=true
# shows it to the mocap too, replay.perception=mocap makes gmr follow the observed held part as well (the table's
# `observes` column says what each regressor saw).
defaults:
  - override /demos: synthetic   # the synthetic world draws the task's spreads
  - override /markers: box
demos:
  n_trials: 8
task:
  held_spread: [0.025, 20.0]
  fixed_spread: [0.1, 15.0]
replay:
  n_trials: 20
  situations:
    enabled: true
hydra:
  sweeper:
    params:
      regressor: gmr,tpgmm,oracle
      replay.situations.held_mm: 0,5,10,20,40
      replay.situations.held_yaw_deg: 0,10,30
