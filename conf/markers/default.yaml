# Rigid-body marker layouts (lfd/world/markers.py, MarkersConfig). Positions in metres.
# The layouts are defined once, in the model (DEFAULT_GRIPPER, DEFAULT_RECEPTACLE); override here
# or on the command line with the whole mapping, e.g. '+markers.gripper={G1:[0.03,0.02,-0.1],...}'.
# gripper:    name -> [x, y, z] in the hand-held gripper's tool frame {G} (origin between the fingertips, z = approach)
# receptacle: name -> [x, y, z] in {R} (F/T sensor site, origin at the centre of the inner floor, z up)
fingers: [F1, F2]            # one per finger tip
finger_marker_offset: 0.012  # d_G = |F1 - F2| - offset (markers 6 mm outside each inner face)
weights: {}                  # optional per-marker fit weights (default 1)
