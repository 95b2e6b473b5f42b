# Controller gains for the planar arm (config/planar2/robot.yaml), SI units: the
# prototype's rules (config/controllers.yaml, reasons there in full) applied to this arm.
# Facts of this arm behind the values (along its path, config/planar2/experiment.yaml):
#   * diag M(q) ~ [0.58-0.65, 0.059] kg m^2 (joint 2 is 10x lighter than joint 1);
#   * the same drives and 5e4 N/m cables as the prototype: the slider-cable mode at
#     ~35 rad/s, damped to ~0.7, so the joint velocity loops stay near 10 rad/s or lower;
#   * gravity torque up to [4.1, 1.5] N m, nominal torque up to [4.0, 1.5] N m; the cables
#     (20-500 N) leave at least [25, 13] N m of head-room above it per joint (an LP per sample).

tension_distribution:
  # The prototype's: a 150 N pretension reference, set-points planned 20 N above the
  # hardware's tau_min (the tension loop's transient error), a 10 ms filter on tau0_d'.
  reference: 150.0
  tension_min: 40.0
  rate_filter_time_constant: 0.01

trajectory_acceptance:
  # As the prototype's (config/controllers.yaml): the tension experiment.yaml's torque box
  # (2, 1) N m takes either way along this arm's path, at most 29 N (LP per sample), rounded
  # up; the path keeps >= 154 N within [40, 500] N.
  tension_margin: 30.0
  max_start_ahead: 10.0            # the trajectory publisher's largest start_delay, as the prototype's

theorem1:
  Lambda: [5.0, 5.0]           # q~ time constant 0.2 s, below the velocity loop (as the prototype)
  # Velocity loops (K_D + F) / M_ii = (4 + 0.3) / 0.6 = 7 rad/s and (0.9 + 0.3) / 0.059 =
  # 20 rad/s: the prototype's joint 1-2 and joint 3 figures, below the 35 rad/s tension loop.
  # K_D_2 = 0.35 (12 rad/s) left 0.03 rad of error at the final hold (0.004 with 0.9): the
  # unmodelled pulley friction (true mu 0.25) is a torque error of a few 0.1 N m on this
  # light joint, and K_D Lambda is what holds against it until adaptation catches up.
  K_D: [4.0, 0.9]
  # The prototype's rule: K_pi,i = max_j rms(Phi_ji)^2 / (K_D,j x 0.5 1/s) along the path,
  # then 10x faster, floored at 0.01 (I_yy_1, which the path barely excites) and 0.1 for m_1
  # (never acts), rounded.  Order: m_1, m r_z_1, m r_x_1, I_yy_1, m_2, m r_z_2, m r_x_2,
  # I_yy_2, F.  With the rule's values (no 10x) the final hold was 0.018 rad off (Theorem 1)
  # and 0.086 rad (Theorem 2) instead of 0.004 and 0.03.
  K_pi: [0.1, 0.3, 4.0, 0.01, 0.05, 5.7, 42.0, 0.024, 0.06]
  # rho / epsilon1 = 1.7 N m s/rad inside the boundary layer, as the prototype: it adds to
  # K_D on both joints, and a thinner layer chatters the set-points behind the 1.4-3 ms
  # command latency.  rho = 0.5 N m is far inside both joints' head-room.
  rho: 0.5
  epsilon1: 0.3
  pi_hat0_factor: 0.9          # section 6.2.2
  max_dt: 0.008                # at most 2 samples integrated per update (as the prototype)
  projection:                  # box around the nominal pi, as the prototype
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

theorem2:
  Lambda: [1.0, 1.0]           # the largest alpha with (24) independent of F (as the prototype)
  K_D: [4.0, 0.9]              # as theorem1
  K_pi: [0.1, 0.3, 4.0, 0.01, 0.05, 5.7, 42.0, 0.024, 0.06]   # as theorem1
  lambda: 0.5                  # the paper's value
  beta0: 0.01                  # the paper's value; sign -beta0 (sigma-modification, adaptive.py)
  beta: 0.01                   # the paper's value
  # zeta_hat^2 / epsilon2 is a linear gain for small sigma, capped by zeta_max: 1.8^2 / 2 =
  # 1.6 N m s/rad, theorem1's rho / epsilon1 inside its layer.  The prototype's cap of 0.5
  # (zeta_max = 1) held zeta_hat at the cap from 1.5 s on: 0.05 rad of error at the
  # final hold instead of 0.03.
  epsilon2: 2.0
  zeta_hat0: 0.5               # the prototype's start, inside [zeta_min, zeta_max]
  zeta_min: 0.0
  zeta_max: 1.8
  pi_hat0_factor: 0.9
  max_dt: 0.008
  projection:
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

pid:
  # The prototype's PID for its joints 2-3 (bench/tune_pid.py's best: K_P = [30, 3],
  # K_I = 8 K_P, K_D = [16, 1.2]) scaled by the inertia ratios of this arm's joints to those,
  # 0.6 / 0.72 and 0.059 / 0.041, and rounded.
  K_P: [25.0, 4.0]
  K_I: [200.0, 32.0]
  K_D: [14.0, 1.6]
  # anti-windup: |K_I int q~| <= the largest gravity torque along the path + ~50 %
  integral_limit: [6.0, 2.5]
  max_dt: 0.008

low_level:
  # The prototype's Theorem 3 gains: the same drives, cables and slider-cable mode
  # (config/controllers.yaml gives the reasons); scalars apply to all 4 cables.
  form: scaled
  Lambda1: 2.5
  K_s: 30.0
  K_r: 2.0
  active_damping: 2000.0       # damping ratio ~0.7 of the 40.9 kg / 5e4 N/m slider-cable mode
  damping_stiffness: 5.0e4     # the nominal cable stiffness (robot.yaml)
  max_dt: 0.008
  friction_feedforward: false
