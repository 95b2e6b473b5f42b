# The planar arm's experiment: a joint-space path through via points (any n; see
# cdsm_core/control/trajectory.py, type joint_via_points), timing and initial error.
trajectory:
  type: joint_via_points           # the paper's plug_path needs the 3-DOF arm's (x, z, phi)
  # C2 through the via points without stopping at them; rest at the first and last point.
  interpolation: smooth
  # Five via points 2.5 / 2.5 / 2.5 / 1.5 s apart: both joints swing through most of their
  # range and reverse (q_d: q1 -0.41 ... 0.40 rad, q2 -0.60 ... 0.84 rad about the hanging
  # pose, the spline overshooting the 0.7 rad point), at up to 0.3 / 0.7 rad/s, the
  # prototype's speeds.  The range stays within about +-0.85 rad, where the guides
  # (robot.yaml, symmetric about q = 0) leave every cable at least half its guide radius
  # as lever arm (|J_kj| >= 0.026 m of r_2 = 0.05 m along the path).
  times: [0.0, 2.5, 5.0, 7.5, 9.0]
  points:
    - [0.4, -0.6]
    - [0.0, 0.5]
    - [-0.4, 0.7]
    - [-0.1, -0.3]
    - [0.2, -0.5]
  hold_duration: 1.0               # hold at the last point to finish a 10 s run, as the paper's
  initial_offset: 0.15             # q(0) = q_d(0) + 0.15 rad on every joint (the paper's 6.2.2)

closure:
  # Torque head-room around the nominal inverse dynamics that `cdsm report` (and
  # test/sim/test_planar2.py) check force closure for [N m]: about half the largest
  # gravity torque at each joint (4.1 and 1.5 N m), rounded up, for feedback and model error.
  torque_box: [2.0, 1.0]
