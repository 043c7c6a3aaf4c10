"""Test data generators for tests and benchmarks (never used by the pipeline).

stats.py      PoseTrajectory lists for the regressors
mocap.py      marker recordings with known poses and faults for the filters
placement.py  references for the placement
replay.py     a hand-scripted box-in-box task solved by IK, for the replay
"""
