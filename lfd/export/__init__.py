"""The robot plan of a finished run, exported for a real Kinova Gen3 (``lfd-export``).

    plan.py      RobotPlan: joint targets q(t) - dq, qd(t), gripper command, impedance gains, from the artefacts
    writers.py   the plan as a rosbag2 (mcap storage) and as CSV; outputs it did not write are never replaced
    cli.py       ``lfd-export RUN_DIR --format mcap|csv --out PATH``

How the plan maps onto the Kortex API and ros2_control: docs/formats.md.
"""
