# Starting gains for generated_3 (config/generated3/robot.yaml, path of config/generated3/experiment.yaml), derived from its model by
# `cdsm gains` (cdsm_core/control/starting_gains.py): the rules of config/controllers.yaml
# as functions of the model.  Not tuned: `cdsm campaign --stage tune` improves on them.
# The modes of M^-1 W along the path spread 111x.

tension_distribution:
  reference: 91.7    # tau_min + 1/6 of [10, 500] N (the prototype: 150 of [20, 800])
  tension_min: 22.2    # tau_min + 2.5 % of the range: the tension loop's transient error
  rate_filter_time_constant: 0.01    # 10 ms filter on the differenced set-point (as the prototype)

trajectory_acceptance:
  tension_margin: 61.0    # 12.5 % of the tension range left to the feedback (the prototype: 100 of 780 N)
  max_start_ahead: 10.0    # the trajectory publisher's largest start_delay

theorem1:
  tuning: [Lambda, K_D, K_pi, rho, epsilon1]
  Lambda: [5.0, 5.0, 5.0]    # the paper's 5 1/s
  K_D: [5.7, 0.9, 0.49]    # fastest mode of M^-1 K_D along the path at 2 omega_c = 70 rad/s: K_D = 2 omega_c W / lambda_W, W = 1/(M^-1)_ii = [0.204, 0.032, 0.018] kg m^2, lambda_W = 2.52
  K_pi: [0.1, 0.034, 3.4, 0.01, 0.01, 0.6, 21.0, 0.01, 0.093, 1.7, 38.0, 0.01, 0.01]    # max_j rms(Phi_ji)^2 / (0.5 K_D,j) along the path, 10x faster, floored at 0.01 (0.1: never excited); order m_1, m_r_z_1, m_r_x_1, I_yy_1, m_2, m_r_z_2, m_r_x_2, I_yy_2, m_3, m_r_z_3, m_r_x_3, I_yy_3, F
  rho: 0.19    # rho / epsilon1 = 1.5 omega_c min lambda_min(M) = 1.5 x 35 x 0.0122: the isotropic robust gain on the arm's lightest mode
  epsilon1: 0.3    # the prototype's layer: a thinner one chatters behind the command latency
  pi_hat0_factor: 0.9
  max_dt: 0.008
  projection:
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

theorem2:
  tuning: [Lambda, K_D, K_pi, zeta_max, epsilon2, beta0]
  Lambda: [1.0, 1.0, 1.0]    # the largest alpha with (24) independent of F
  K_D: [5.7, 0.9, 0.49]    # as theorem1
  K_pi: [0.1, 0.034, 3.4, 0.01, 0.01, 0.6, 21.0, 0.01, 0.093, 1.7, 38.0, 0.01, 0.01]    # as theorem1
  lambda: 0.5
  beta0: 0.01
  beta: 0.01
  epsilon2: 2.0
  zeta_hat0: 0.57    # half the cap
  zeta_min: 0.0
  zeta_max: 1.1    # zeta_max^2 / epsilon2 = theorem1's rho / epsilon1
  pi_hat0_factor: 0.9
  max_dt: 0.008
  projection:
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

pid:
  tuning: [K_P, K_I, K_D]
  K_P: [23.0, 3.6, 2.0]    # fastest mode of M^-1 K_P at (0.48 omega_c)^2 = (16.8 rad/s)^2, the prototype's tuned PID (bench/tune_pid.py)
  K_I: [150.0, 24.0, 13.0]    # 6.73 K_P: the prototype's 8 1/s lowered by 2^-1/4 steps until PID on the rigid arm linearised along the path (M, dG/dq) is stable
  K_D: [11.0, 1.8, 0.97]    # fastest mode of M^-1 K_D at 4 omega_c = 140 rad/s, the prototype's tuned PID
  integral_limit: [11.0, 6.4, 1.8]    # 1.5 x the largest gravity torque along the path (at least 0.5 N m)
  max_dt: 0.008

pd_gravity:
  tuning: [K_P, K_D]
  K_P: [23.0, 3.6, 2.0]    # = pid (the same joint bandwidth and damping)
  K_D: [11.0, 1.8, 0.97]    # = pid (the same joint bandwidth and damping)

theorem1_fixed:
  tuning: [Lambda, K_D, rho, epsilon1]
  adaptation: false    # the ablation: theorem1 with adaptation off
  Lambda: [5.0, 5.0, 5.0]
  K_D: [5.7, 0.9, 0.49]
  K_pi: [0.1, 0.034, 3.4, 0.01, 0.01, 0.6, 21.0, 0.01, 0.093, 1.7, 38.0, 0.01, 0.01]
  rho: 0.19
  epsilon1: 0.3
  pi_hat0_factor: 0.9
  max_dt: 0.008

theorem1_no_robust:
  tuning: [Lambda, K_D, K_pi]
  Lambda: [5.0, 5.0, 5.0]
  K_D: [5.7, 0.9, 0.49]
  K_pi: [0.1, 0.034, 3.4, 0.01, 0.01, 0.6, 21.0, 0.01, 0.093, 1.7, 38.0, 0.01, 0.01]
  epsilon1: 0.3
  pi_hat0_factor: 0.9
  max_dt: 0.008
  projection:
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1
  rho: 0.0    # the ablation: theorem1 without its robust term

low_level:
  form: scaled
  Lambda1: 2.5    # omega_c / 14: the slider-cable mode omega_c = sqrt(k / m_r) = sqrt(50000 / 40.9) = 35 rad/s (the prototype: 2.5 at 35)
  K_s: 30.0    # 0.886 omega_c - 1 (the prototype: 30 at 35 rad/s)
  K_r: 2.0    # the paper's value
  active_damping: 2000.0    # damping ratio 0.7 of the slider-cable mode: 2 x 0.7 sqrt(k m_r)
  damping_stiffness: 50000.0    # the nominal cable stiffness (robot config)
  max_dt: 0.008
  friction_feedforward: false
