# The box-in-box scene shared by the synthetic demonstrations and the replay (lfd/world/task.py).
# 50 mm box, 1 mm clearance per side, 25 mm deep receptacle with a 3 mm lead-in on the rim:
# a box arriving more than ~4 mm off the hole's centre lands on the rim.
table_height: 0.75
p_W_R: [0.0, 0.0, 0.80]
yaw_W_R: 0.0
box_size: 0.05
box_height: 0.05
box_mass: 0.1
clearance: 0.001
wall_height: 0.025
wall_thickness: 0.008
chamfer: 0.003
floor_thickness: 0.005
receptacle_mass: 0.4
box_start: [-0.25, 0.10, 0.0]
grasp_height: 0.038
friction_box: 0.3
gripper:
  open_width: 0.085
  pad_thickness: 0.005
  pad_width: 0.022
  pad_height: 0.016
  palm_gap: 0.022
  palm_mass: 0.25
  finger_mass: 0.02
  grip_force: 24.0
  finger_kp: 2000.0
  friction: 1.0
