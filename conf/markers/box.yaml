# The box carries four markers (in {B}: bottom-face centre, z up), so the filter recovers its start
# pose {B0} per trial: three on the top face, one on a side the fingers do not touch (asymmetric).
#   lfd markers=box task.held_spread=[0.05,30] task.fixed_spread=[0.1,45] regressor=tpgmm
box:
  B1: [0.018, 0.018, 0.052]
  B2: [-0.018, 0.016, 0.052]
  B3: [-0.014, -0.018, 0.052]
  B4: [0.008, -0.027, 0.030]
