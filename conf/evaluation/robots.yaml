# Your robot (issue 28): the best configuration of the headline table (gmr, the box's start pose perceived
# by mocap, the wrench servo) on the Franka Panda and the UR5e, each with its own nominal gains, on the
# held-out draws (`lfd-eval --table robots --split evaluation`); the Gen3's row is the headline table's
# `perceiving_wrench_servo`. Each row has its own placement (the robots differ), so its own upstreams.
description: >
  The headline's best configuration (gmr, box pose perceived by mocap, wrench_servo, default displacement,
  box at task.box_start) on the Panda and the UR5e; the Gen3 is the headline table's row.
robots: 10          # robot_error.seed: development 0-9, evaluation 1000-1009
demo_sets: 3        # demos.seed (= seed): development 0-2, evaluation 1000-1002
trials: 30          # replay.n_trials: each robot's own 30 displacements
rows:
  - name: panda_perceiving_wrench_servo
    overrides: [robot=panda, markers=box, replay.perception=mocap, adaptation=wrench_servo]
  - name: ur5e_perceiving_wrench_servo
    overrides: [robot=ur5e, markers=box, replay.perception=mocap, adaptation=wrench_servo]
