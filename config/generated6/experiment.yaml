# The generated 6-link arm's experiment: generated3's travelling wave, run down six joints
# (cdsm_core/control/trajectory.py, type joint_via_points).
trajectory:
  type: joint_via_points
  interpolation: smooth            # C2 through the via points; rest at the first and last
  # q_k at via point j = 0.15 sin(j pi/2 - k pi/3), k = 0..5: a wave that runs down the chain, a
  # quarter period between via points (2.5 s), each joint a sixth of a period behind the one
  # above it (one whole wave along the arm), back where it started at 9 s.  0.15 rad keeps
  # the path (with the initial offset) inside the family's +-0.54 rad and its speed under the
  # 0.29 rad/s velocity limit (robot.yaml; test/control/test_starting_gains.py checks both).
  times: [0.0, 2.5, 5.0, 7.5, 9.0]
  points:
    - [0.0, -0.13, -0.13, 0.0, 0.13, 0.13]
    - [0.15, 0.075, -0.075, -0.15, -0.075, 0.075]
    - [0.0, 0.13, 0.13, 0.0, -0.13, -0.13]
    - [-0.15, -0.075, 0.075, 0.15, 0.075, -0.075]
    - [0.0, -0.13, -0.13, 0.0, 0.13, 0.13]
  hold_duration: 1.0               # hold at the last point to finish a 10 s run, as the paper's
  # q(0) = q_d(0) + 0.05 rad on every joint, as generated3: a third of the paper's 0.15
  # (6.2.2), the offsets of the joints in series adding up at the tip.
  initial_offset: 0.05

closure:
  # Torque head-room around the nominal inverse dynamics that `cdsm report` checks force
  # closure for [N m]: about half the largest gravity torque along the path at each joint,
  # rounded up: 6.5, 5.4, 3.5, 1.7, 0.5, 0 N m along the path (the nominal model); 0.1 N m
  # at joint 6, which the wave loads with no gravity (the joint angles sum to 0, so the
  # last link hangs plumb).
  torque_box: [3.3, 2.7, 1.8, 0.9, 0.3, 0.1]
