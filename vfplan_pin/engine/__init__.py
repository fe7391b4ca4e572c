"""The engine: the virtual-force loop, eq (15) dynamics, problems, results, the planner contract."""
