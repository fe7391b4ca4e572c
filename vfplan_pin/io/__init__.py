"""Layer 4, input and output: YAML scenarios and robot files, MoveIt problems, result files."""
