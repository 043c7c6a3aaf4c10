# @package _global_
# The project's formulas: every model's default (docs/concepts.md, "Paper mode and project mode").
