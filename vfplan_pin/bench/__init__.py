"""Benchmarks that ship with the package: MotionBenchMaker (:mod:`.mbm`) and the soak (:mod:`.soak`)."""
