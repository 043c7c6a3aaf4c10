# weighted sum: each term is a cost section validated through the registry (its own weight, from
# its model unless the term sets one). A yaml because the model has no default terms.
name: sum
terms:
  - {name: manipulability}
  - {name: joint_limits}
