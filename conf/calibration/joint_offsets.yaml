# Recalibration (lfd/calibration/methods.py): base pose from markers on the base, then joint offsets
# dq (+ a base correction) by Levenberg-Marquardt on mocap measurements of tool markers at n_poses.
name: joint_offsets
n_poses: 20
pose_spread_deg: 25.0           # poses = task path samples + uniform spread per joint
marker_noise_mm: 0.2            # mocap noise per coordinate (1 sigma)
# tool_markers: the markers on the robot's gripper in {E}; default: the gripper layout of lfd/world/markers.py
base_markers: {S1: [0.060, 0.000, 0.040], S2: [0.000, 0.060, 0.090], S3: [-0.060, 0.000, 0.060], S4: [0.000, -0.060, 0.120], S5: [0.045, 0.045, 0.140]}
refine_base: true
iterations: 30
