"""The robot replay in MuJoCo, on the task scene of ``lfd.world.scene``.

    config.py        section ``replay`` (ReplayConfig: trials, displacement, success criteria, physics)
    robot.py         the Gen3 + gripper in MuJoCo at its true base
    trial.py         ReplayPlan and one trial: the 1 kHz control loop around mj_step1/mj_step2
    contacts.py      the deepest contact penetration per pair type (box-receptacle, pad-box, arm, ...)
    success.py       the box-seated test on a trial's final state
    displacement.py  the per-trial box start displacements
    pool.py          many trials across processes
    render.py        offscreen frames of one trial

Modules import ``mujoco`` inside their functions where practical, so importing the package is cheap.
"""
