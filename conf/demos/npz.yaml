# npz recordings: t (N,), labels (M,), markers (N, M, 3), optional wrench_t, wrench, units, truth_*.
name: npz
path: data/demos/*.npz
duration_s: [1.0, 3600.0]  # plausible trial length [min, max], s: outside, a wrong clock unit or rate is refused
rate_hz: [10.0, 10000.0]    # plausible marker frame rate [min, max], Hz
