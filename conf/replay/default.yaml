# Replay trials in MuJoCo (lfd/sim/config.py: ReplayConfig). The robot's own errors are the
# robot_error section (conf/robot_error/default.yaml).
n_trials: 30
displacement:                   # box start pose, per trial, in {R}
  distribution: normal          # normal (sigma) | uniform (+-)
  pos_mm: 3.0                   # x and y
  yaw_deg: 5.0
  scale: 1.0                    # multiplies both (0 = no displacement): lfd -m replay.displacement.scale=0,1
  seed: null                    # null: from the run's seed
success:                        # box seated at the end
  pos_tol_mm: 2.0               # |x|, |y| of {B} in {R}
  height_tol_mm: 2.0            # |z| of {B} in {R}
  tilt_tol_deg: 3.0
  require_released: true        # no gripper-box contact at the end
workers: 0                      # processes; 0 = all cores (1 inside a Hydra joblib launcher job)
timestep: 0.001                 # physics and control period, s
log_rate_hz: 100.0
settle_s: 1.0                   # last reference held after the path
start_s: 0.3                    # first reference held before it starts
grasp_width_tol: 0.004          # d_ref < box_size + this: grasping
grip_squeeze: 0.05              # finger target below d_ref while grasping (closes fully: grip_force squeezes)
payload_ramp_s: 0.3
impratio: 10.0
box_nominal: grasp              # undisplaced box: under the planned grasp (grasp) or at task.box_start (task)
render_frames: 0                # >0: offscreen frames of trial 0 in one contact sheet (MUJOCO_GL=egl)
