# The CASPR 2R arm's experiment: CASPR's own joint trajectory "traj_MPC_test" of the same
# model (https://github.com/darwinlau/CASPR, commit a6971eeb65c4,
# data/model_config/models/examples/Example_2R_planar_XZ/Example_2R_planar_XZ_trajectories.xml):
# a quintic from rest at q = (0, 0) to rest at (0.1, 0.1) rad in 5 s, q' = q'' = 0 at both
# points -- cdsm's rest_to_rest quintic (cdsm_core/control/trajectory.py) is that polynomial.
trajectory:
  type: joint_via_points
  interpolation: rest_to_rest      # CASPR's <quintic_spline_trajectory>, q_dot = q_ddot = 0 at each point
  times: [0.0, 5.0]                # <point time="5">
  points:
    - [0.0, 0.0]                   # <q>0.0 0.0</q>
    - [0.1, 0.1]                   # <q>0.1 0.1</q>
  # hold 5 s at the end to finish a 10 s run, as the paper's (CASPR's trajectory ends at 5 s)
  hold_duration: 5.0
  # q(0) = q_d(0) + 0.05 rad on each joint: a third of the paper's 0.15 (6.2.2), as
  # config/generated3/ -- half the path's own 0.1 rad travel, on an arm whose cables hold it
  # with only [10, 100] N.
  initial_offset: 0.05

closure:
  # Torque head-room around the nominal inverse dynamics that `cdsm report` checks force
  # closure for [N m]: about half the largest gravity torque along the path and its offset
  # (0.24, 0.097 N m at q = 0.15 rad, the nominal model), rounded up.
  torque_box: [0.12, 0.05]
