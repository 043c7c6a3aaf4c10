# C3D recordings (ezc3d), one trial per file. Ground truth <stem>.truth.npz beside a file is loaded.
name: c3d
path: data/demos/*.c3d
units: auto          # auto = POINT:UNITS; or m / cm / mm to override
forces: null         # {Fx: <analog label>, ..., Mz: <label>}; null = find Fx..Mz by label
wrench_sign: 1       # -1 if the sensor reports the reaction on itself
tare_s: 0.0          # subtract the mean wrench of the first seconds (0 = off)
duration_s: [1.0, 3600.0]  # plausible trial length [min, max], s: outside, a wrong clock unit or rate is refused
rate_hz: [10.0, 10000.0]    # plausible marker frame rate [min, max], Hz
