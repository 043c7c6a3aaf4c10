# weighted sum: each term is a cost section validated through the registry (its own weight).
# A yaml because the model has no default terms.
name: sum
terms:
  - {name: manipulability, weight: 5000.0}
  - {name: joint_limits, weight: 1.0}
