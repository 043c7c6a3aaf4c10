# lfd: the whole paper on the built-in synthetic world.  One implementation per stage group;
# override on the command line (`lfd regressor=promp controller.stiffness=200`), sweep with -m.
defaults:
  - demos: synthetic
  - markers: default
  - task: default
  - filter: se3_dls
  - regressor: gmr
  - robot: gen3
  - cost: manipulability
  - solver: pmp
  - base_optimiser: grid
  - calibration: joint_offsets
  - controller: joint_impedance
  - replay: default
  - robot_error: default
  - analysis: default
  - _self_

seed: 0                 # every random draw of every stage derives from it
stages: [demos, filter, regressor, placement, calibration, replay, analysis]
resume: false           # true: reuse the latest earlier run's finished stages
run_dir: null           # or a run directory: reuse its finished stages, write there
cache_dir: ~/.cache/lfd # synthetic demonstrations are generated once and kept here
plugin_dirs: [plugins]  # folders whose *.py files register implementations
progress: true

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
