"""The world both the synthetic demonstrations (``lfd.synth``) and the robot replay (``lfd.sim``) live in.

    task.py         section ``task``: frames, the box, the receptacle, the gripper's geometry
    scene.py        the task scene in MuJoCo, built in code (table, receptacle on its F/T sensor, box,
                    the gripper, the demonstrator's hand)
    markers.py      section ``markers``: the one marker layout of the gripper and the receptacle
    robot_error.py  section ``robot_error``: the simulated robot's true joint offsets and base error
    ft_sensor.py    section ``ft_sensor``: the one F/T sensor model (filter, 1 kHz, bias, drift, noise,
                    quantisation, tare) the demonstrations and the replay are both measured with

Below synth and sim: it imports neither.
"""
