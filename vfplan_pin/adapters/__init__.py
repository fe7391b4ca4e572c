"""Adapters at the edges: OMPL, Ruckig, Meshcat, matplotlib, the HTML report and the QP solvers."""
