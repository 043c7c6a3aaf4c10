# The simulated robot's true errors (lfd/world/robot_error.py: RobotError): it really stands at a
# slightly wrong base with encoder offsets, drawn once with their own seed (the same robot in every run).
joint_offset_sigma_deg: 0.5     # encoder offsets, 1 sigma per joint
base_pos_sigma_mm: 2.0          # base placement error, 1 sigma per axis
base_rot_sigma_deg: 0.2         # base orientation error, 1 sigma per axis
seed: 7
