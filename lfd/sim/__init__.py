"""The robot replay in MuJoCo, on the task scene of ``lfd.world.scene``.

    config.py        section ``replay`` (ReplayConfig: trials, displacement, success criteria, physics)
    robot.py         the Gen3 + gripper in MuJoCo at its true base (with its link-length errors)
    true_arm.py      the drawn robot at rest: true tool poses and encoder readings for the calibration
    accuracy.py      tool error at the grasp and the release, in-hand and seat errors of the trials
    plan.py          ReplayPlan (what a trial needs, picklable) and TrialResult
    trial_setup.py   before the loop: the compiled model, the controller's own model and targets, physics draws
    trial.py         one trial: the 1 kHz control loop around mj_step1/mj_step2
    contacts.py      the deepest contact penetration per pair type (held-fixed, pad-held, arm, ...)
    success.py       the box-seated test on a trial's final state
    displacement.py  the per-trial box start displacements
    pool.py          many trials across processes
    render.py        offscreen frames of one trial

Modules import ``mujoco`` inside their functions where practical, so importing the package is cheap.
"""
