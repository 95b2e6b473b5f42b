# Starting gains for generated_6 (config/generated6/robot.yaml, path of config/generated6/experiment.yaml), derived from its model by
# `cdsm gains` (cdsm_core/control/starting_gains.py): the rules of config/controllers.yaml
# as functions of the model.  Not tuned: `cdsm campaign --stage tune` improves on them.
# The modes of M^-1 W along the path spread 2906x.
# WARNING: beyond 300x one gain per joint cannot place them all: expect slow, poorly damped modes (cdsm_core/control/starting_gains.py, "Where diagonal gains stop").

tension_distribution:
  reference: 91.7    # tau_min + 1/6 of [10, 500] N (the prototype: 150 of [20, 800])
  tension_min: 22.2    # tau_min + 2.5 % of the range: the tension loop's transient error
  rate_filter_time_constant: 0.01    # 10 ms filter on the differenced set-point (as the prototype)

trajectory_acceptance:
  tension_margin: 61.0    # 12.5 % of the tension range left to the feedback (the prototype: 100 of 780 N)
  max_start_ahead: 10.0    # the trajectory publisher's largest start_delay

theorem1:
  tuning: [Lambda, K_D, K_pi, rho, epsilon1]
  Lambda: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]    # the paper's 5 1/s
  K_D: [0.6, 0.094, 0.065, 0.064, 0.062, 0.048]    # fastest mode of M^-1 K_D along the path at 2 omega_c = 70.1 rad/s: K_D = 2 omega_c W / lambda_W, W = 1/(M^-1)_ii = [0.027, 0.004, 0.003, 0.003, 0.003, 0.002] kg m^2, lambda_W = 3.12
  K_pi: [0.1, 0.32, 32.0, 0.01, 0.013, 5.8, 200.0, 0.032, 0.23, 13.0, 280.0, 0.033, 1.0, 11.0, 290.0, 0.042, 2.1, 3.9, 300.0, 0.027, 2.7, 0.016, 400.0, 0.1, 0.027]    # max_j rms(Phi_ji)^2 / (0.5 K_D,j) along the path, 10x faster, floored at 0.01 (0.1: never excited); order m_1, m_r_z_1, m_r_x_1, I_yy_1, m_2, m_r_z_2, m_r_x_2, I_yy_2, m_3, m_r_z_3, m_r_x_3, I_yy_3, m_4, m_r_z_4, m_r_x_4, I_yy_4, m_5, m_r_z_5, m_r_x_5, I_yy_5, m_6, m_r_z_6, m_r_x_6, I_yy_6, F
  rho: 0.016    # rho / epsilon1 = 1.5 omega_c min lambda_min(M) = 1.5 x 35 x 0.00101: the isotropic robust gain on the arm's lightest mode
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
  Lambda: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]    # the largest alpha with (24) independent of F
  K_D: [0.6, 0.094, 0.065, 0.064, 0.062, 0.048]    # as theorem1
  K_pi: [0.1, 0.32, 32.0, 0.01, 0.013, 5.8, 200.0, 0.032, 0.23, 13.0, 280.0, 0.033, 1.0, 11.0, 290.0, 0.042, 2.1, 3.9, 300.0, 0.027, 2.7, 0.016, 400.0, 0.1, 0.027]    # as theorem1
  lambda: 0.5
  beta0: 0.01
  beta: 0.01
  epsilon2: 2.0
  zeta_hat0: 0.16    # half the cap
  zeta_min: 0.0
  zeta_max: 0.33    # zeta_max^2 / epsilon2 = theorem1's rho / epsilon1
  pi_hat0_factor: 0.9
  max_dt: 0.008
  projection:
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

pid:
  tuning: [K_P, K_I, K_D]
  K_P: [2.4, 0.38, 0.26, 0.26, 0.25, 0.2]    # fastest mode of M^-1 K_P at (0.48 omega_c)^2 = (16.8 rad/s)^2, the prototype's tuned PID (bench/tune_pid.py)
  K_I: [14.0, 2.2, 1.5, 1.5, 1.4, 1.1]    # 5.66 K_P: the prototype's 8 1/s lowered by 2^-1/4 steps until PID on the rigid arm linearised along the path (M, dG/dq) is stable
  K_D: [1.2, 0.19, 0.13, 0.13, 0.12, 0.097]    # fastest mode of M^-1 K_D at 4 omega_c = 140 rad/s, the prototype's tuned PID
  integral_limit: [9.8, 8.0, 5.2, 2.6, 0.76, 0.5]    # 1.5 x the largest gravity torque along the path (at least 0.5 N m)
  max_dt: 0.008

pd_gravity:
  tuning: [K_P, K_D]
  K_P: [2.4, 0.38, 0.26, 0.26, 0.25, 0.2]    # = pid (the same joint bandwidth and damping)
  K_D: [1.2, 0.19, 0.13, 0.13, 0.12, 0.097]    # = pid (the same joint bandwidth and damping)

theorem1_fixed:
  tuning: [Lambda, K_D, rho, epsilon1]
  adaptation: false    # the ablation: theorem1 with adaptation off
  Lambda: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
  K_D: [0.6, 0.094, 0.065, 0.064, 0.062, 0.048]
  K_pi: [0.1, 0.32, 32.0, 0.01, 0.013, 5.8, 200.0, 0.032, 0.23, 13.0, 280.0, 0.033, 1.0, 11.0, 290.0, 0.042, 2.1, 3.9, 300.0, 0.027, 2.7, 0.016, 400.0, 0.1, 0.027]
  rho: 0.016
  epsilon1: 0.3
  pi_hat0_factor: 0.9
  max_dt: 0.008

theorem1_no_robust:
  tuning: [Lambda, K_D, K_pi]
  Lambda: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
  K_D: [0.6, 0.094, 0.065, 0.064, 0.062, 0.048]
  K_pi: [0.1, 0.32, 32.0, 0.01, 0.013, 5.8, 200.0, 0.032, 0.23, 13.0, 280.0, 0.033, 1.0, 11.0, 290.0, 0.042, 2.1, 3.9, 300.0, 0.027, 2.7, 0.016, 400.0, 0.1, 0.027]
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
  Lambda1: 2.5    # omega_c / 14: the slider-cable mode omega_c = sqrt(k / m_r) = sqrt(14600 / 11.9) = 35 rad/s (the prototype: 2.5 at 35)
  K_s: 30.0    # 0.886 omega_c - 1 (the prototype: 30 at 35 rad/s)
  K_r: 2.0    # the paper's value
  active_damping: 580.0    # damping ratio 0.7 of the slider-cable mode: 2 x 0.7 sqrt(k m_r)
  damping_stiffness: 14600.0    # the nominal cable stiffness (robot config)
  max_dt: 0.008
  friction_feedforward: false
