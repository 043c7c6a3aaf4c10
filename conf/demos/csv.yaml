# CSV recordings: OptiTrack Motive export or a wide CSV (time,<label>_x,<label>_y,<label>_z,...).
name: csv
path: data/demos/*.csv
format: auto         # auto | motive | wide
units: auto          # auto = Motive's Length Units (wide CSV: m); or m / cm / mm
up_axis: auto        # auto = y for Motive (rotated to z-up), z for wide CSV
duration_s: [1.0, 3600.0]  # plausible trial length [min, max], s: outside, a wrong clock unit or rate is refused
rate_hz: [10.0, 10000.0]    # plausible marker frame rate [min, max], Hz
