"""Readers of motion-capture files (registry kind ``demos``): one file = one trial.

    common.py       units, ground-truth files, globbing and the missing-sample rules all formats share
    c3d.py          read_c3d (ezc3d in a bounded child)
    csv_export.py   read_csv: OptiTrack Motive exports and plain wide CSV
    npz.py          read_npz
    rosbag.py       RosbagReader: ROS 2 bags (rosbag2, sqlite3 or mcap), marker arrays or rigid-body poses
    sources.py      the registered ``demos`` sources c3d | csv | npz | rosbag

Everything is converted to SI at this boundary (metres, seconds, N, N*m) and what was converted is
recorded in ``MarkerRecording.units_note``. Missing samples become NaN: empty cells, ``nan``, ``inf``
and coordinates beyond |x| > ``faults.MAX_COORD_M`` (1e5 m, implausible: a glitch or a garbage
float), counted in ``units_note``. Wrench samples with a non-finite component or beyond the
plausibility bounds (``faults.MAX_FORCE_N`` 1e4 N, ``faults.MAX_MOMENT_NM`` 1e3 N*m) are dropped and
counted; more than 1 % of them (and > 10) is an error (a corrupt data block or wrong units); no
usable sample left (an all-NaN F/T channel set) means the trial has no wrench (``wrench = None``,
said in ``units_note``). A ground-truth file beside a recording (``<stem>.truth.npz``, written by
the synthetic world or by ``lfd.mocap.writers``) is loaded into ``MarkerRecording.truth``.
Unreadable input raises ``InputError`` naming the file.

C3D (``demos=c3d``, read with ezc3d)
    The header and parameter section are validated in pure Python first (``lfd.mocap.c3dcheck``:
    ezc3d segfaults, hangs or allocates gigabytes on some corrupt parameter sections), then ezc3d
    reads the file in a forked child process bounded in time and address space.
    Labelled POINT data (``POINT:LABELS``, ``LABELS2`` ...), units from ``POINT:UNITS`` (mm, cm, m;
    overridable with ``units``), rate ``POINT:RATE``. Points ezc3d returns as NaN, or with a negative
    residual (the C3D "invalid" flag), are missing. Force/torque from ANALOG channels (already scaled
    by ezc3d): by the configured ``forces`` map {Fx: label, ..., Mz: label}, else by label
    (case-insensitive ``Fx``..``Mz``, also ``Force.Fx1``-style names); ``ANALOG:UNITS`` N / kN and
    N*m / Nmm are converted. Both clocks start at the first point frame:
    t_point = i / POINT:RATE, t_analog = j / ANALOG:RATE. The wrench is taken as expressed in {R}
    (the F/T sensor site); ``wrench_sign`` and ``tare_s`` (subtract the mean of the first seconds)
    adapt a sensor's reading convention to "wrench on {R}".

CSV (``demos=csv``), two layouts, told apart by the first cell (``format: auto``):
    * OptiTrack Motive export: a metadata row ``Format Version,<v>,...,Length Units,Millimeters,...``,
      an optional blank row, then header rows whose first or second cell is ``Type`` (Marker /
      Rigid Body / Rigid Body Marker ...), ``Name``, ``ID``, an unnamed row with Position/Rotation,
      and ``Frame,Time (Seconds),X,Y,Z,...``; then one row per frame, empty cells where a marker was
      occluded. Only ``Marker`` columns with ``Position`` X/Y/Z are read (Rigid Body Marker columns
      are Motive's constraint positions, not measurements). Names ``Asset:Label`` are matched by
      ``Label`` when that is unique. Units from ``Length Units``; Motive is Y-up, so with
      ``up_axis: auto`` positions are rotated to z-up: (x, y, z) -> (x, -z, y).
    * Plain wide CSV: header ``time,<label>_x,<label>_y,<label>_z,...`` (``t`` also accepted for the
      time column, any order of labels), optional ``Fx,Fy,Fz,Mx,My,Mz`` columns on the same clock;
      empty cells or ``nan`` = missing; z-up; units from ``units`` (default m).

ROS 2 bags (``demos=rosbag``): see the docstring of ``rosbag.py`` and docs/formats.md.

NPZ (``demos=npz``)
    Arrays ``t`` (N,), ``labels`` (M,) str, ``markers`` (N, M, 3), optional ``wrench_t`` (K,),
    ``wrench`` (K, 6), ``units`` (str: m / mm / cm, default m), and ``truth_<key>`` arrays
    (or a sibling ``<stem>.truth.npz``).
"""
