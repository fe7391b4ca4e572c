# Denso VS-6556, as in the paper (Section IV).  Kinematics: denso_vs6556.urdf
# (see README.md in this folder for where every number comes from).
name: denso_vs6556
urdf: denso_vs6556.urdf
srdf: denso_vs6556.srdf   # self-collision: pairs disabled by sampling (see the file)
end_effector_frame: flange
# Vmax of eq (10) [m/s].  Er = V/Vmax sizes D_max.  The planner runs in the
# paper's pseudo-time (dt = 0.1 s); with the paper's constants the flange moves
# at up to ~0.1 m/s, so Vmax = 0.2 m/s lets Er span about 0..0.5.  The arm's
# real top speed (several m/s) would keep Er near 0 and D_max on D_min.
vmax: 0.2
# The paper covers the arm with 3 ellipsoids, Kp = 1.05, 1.15, 1.15.  Foci are
# in the named link frame [m], on the link's principal axis, placed by
# `vfplan covers` fitting (vfplan_pin/covers.py, with Kp fixed to the paper's):
# the smallest D_min of that Kp containing all of the link's collision geometry.
# The slender Kp = 1.05 upper-arm cover therefore reaches 0.2 m below J2.
# Links without a cover: base_link, link1 (the J1 column), link3 (elbow
# housing) and link6 (flange disc), as in the paper.
ellipsoids:
  - {name: upper_arm, frame: link2, p1: [0, 0, -0.188], p2: [0, 0, 0.357], kp: 1.05}
  - {name: forearm, frame: link4, p1: [0, 0, -0.023], p2: [0, 0, 0.171], kp: 1.15}
  - {name: wrist, frame: link5, p1: [0, 0, -0.095], p2: [0, 0, 0.095], kp: 1.15}
# Timing limits (vfplan_pin/timing.py).  DENSO publishes only joint speeds
# (262.5, 240, 300, 300, 300, 480 deg/s = the URDF limits).  Our rule: full
# speed in 0.2 s (a = v / 0.2 s), acceleration ramps of 50 ms (j = a / 0.05 s).
acceleration_limits: [22.91, 20.94, 26.18, 26.18, 26.18, 41.89]   # [rad/s^2]
jerk_limits: [458.1, 418.9, 523.6, 523.6, 523.6, 837.8]            # [rad/s^3]
# Pairs (robot link, obstacle name) that may touch: the base stands on the bench.
allowed_contacts:
  - [base_link, bench]
