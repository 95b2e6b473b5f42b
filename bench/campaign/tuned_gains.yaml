# Gains chosen by `cdsm campaign --stage tune` (cdsm_core/study/tuning.py): for each law the
# best trial of its study in tuning.db (TPE + median pruning, 64 trials x
# 10 training realisations at most, the same for every law); `section` is the
# law's controllers.yaml section with the multipliers applied.
theorem1:
  section:
    tuning:
    - Lambda
    - K_D
    - K_pi
    - rho
    - epsilon1
    Lambda:
    - 19.33
    - 19.33
    - 19.33
    K_D:
    - 10.81
    - 2.163
    - 0.1622
    K_pi:
    - 0.07522
    - 0.1504
    - 0.6018
    - 0.007522
    - 0.03009
    - 1.655
    - 1.956
    - 0.007522
    - 0.3009
    - 39.11
    - 9.628
    - 0.007522
    - 0.007522
    rho: 1.962
    epsilon1: 0.9045
    pi_hat0_factor: 0.9
    max_dt: 0.008
    projection:
      enabled: true
      relative_width: 0.5
      absolute_width: 0.05
      boundary_layer: 0.1
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 59
  training_cost: 0.07855137577873153
  runs: 580
  multipliers:
    Lambda: 3.8665452307614157
    K_D: 0.5407101886273166
    K_pi: 1.329413439645616
    rho: 3.9243546512158742
    epsilon1: 3.0148756576870017
theorem2:
  section:
    tuning:
    - Lambda
    - K_D
    - K_pi
    - zeta_max
    - epsilon2
    - beta0
    Lambda:
    - 3.965
    - 3.965
    - 3.965
    K_D:
    - 58.28
    - 11.66
    - 0.8741
    K_pi:
    - 0.1744
    - 0.3489
    - 1.395
    - 0.01744
    - 0.06977
    - 3.837
    - 4.535
    - 0.01744
    - 0.6977
    - 90.7
    - 22.33
    - 0.01744
    - 0.01744
    lambda: 0.5
    beta0: 0.01145
    beta: 0.01
    epsilon2: 1.08
    zeta_hat0: 0.6049
    zeta_min: 0.0
    zeta_max: 1.21
    pi_hat0_factor: 0.9
    max_dt: 0.008
    projection:
      enabled: true
      relative_width: 0.5
      absolute_width: 0.05
      boundary_layer: 0.1
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 56
  training_cost: 0.14463338708982806
  runs: 604
  multipliers:
    Lambda: 3.964556749112329
    K_D: 2.9137739648391476
    K_pi: 0.5732989038908575
    zeta_max: 1.2097457491406014
    epsilon2: 0.5399500686102905
    beta0: 1.144976334834121
pid:
  section:
    tuning:
    - K_P
    - K_I
    - K_D
    K_P:
    - 77.28
    - 15.46
    - 1.546
    K_I:
    - 315.6
    - 63.12
    - 6.312
    K_D:
    - 99.0
    - 19.8
    - 1.485
    integral_limit:
    - 40.0
    - 25.0
    - 5.0
    max_dt: 0.008
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 42
  training_cost: 0.22344113593693077
  runs: 490
  multipliers:
    K_P: 0.5151745884641145
    K_I: 0.26300757222345766
    K_D: 1.237520326227862
pd_gravity:
  section:
    tuning:
    - K_P
    - K_D
    K_P:
    - 397.4
    - 79.49
    - 7.949
    K_D:
    - 105.2
    - 21.05
    - 1.578
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 40
  training_cost: 0.21499054369432657
  runs: 448
  multipliers:
    K_P: 2.6496483592308975
    K_D: 1.3154074499099206
theorem1_fixed:
  section:
    tuning:
    - Lambda
    - K_D
    - rho
    - epsilon1
    adaptation: false
    Lambda:
    - 19.55
    - 19.55
    - 19.55
    K_D:
    - 15.6
    - 3.12
    - 0.234
    K_pi:
    - 0.1
    - 0.2
    - 0.8
    - 0.01
    - 0.04
    - 2.2
    - 2.6
    - 0.01
    - 0.4
    - 52.0
    - 12.8
    - 0.01
    - 0.01
    rho: 0.3295
    epsilon1: 1.02
    pi_hat0_factor: 0.9
    max_dt: 0.008
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 59
  training_cost: 0.1692836602384421
  runs: 454
  multipliers:
    Lambda: 3.9108286523314515
    K_D: 0.7801249418473728
    rho: 0.6589337800945751
    epsilon1: 3.400261362379168
theorem1_no_robust:
  section:
    tuning:
    - Lambda
    - K_D
    - K_pi
    Lambda:
    - 19.67
    - 19.67
    - 19.67
    K_D:
    - 10.91
    - 2.182
    - 0.1636
    K_pi:
    - 0.05266
    - 0.1053
    - 0.4213
    - 0.005266
    - 0.02107
    - 1.159
    - 1.369
    - 0.005266
    - 0.2107
    - 27.39
    - 6.741
    - 0.005266
    - 0.005266
    rho: 0.0
    epsilon1: 0.3
    pi_hat0_factor: 0.9
    max_dt: 0.008
    projection:
      enabled: true
      relative_width: 0.5
      absolute_width: 0.05
      boundary_layer: 0.1
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 49
  training_cost: 0.10207243789705768
  runs: 490
  multipliers:
    Lambda: 3.9347071565315925
    K_D: 0.5454222925961774
    K_pi: 1.8988033409942318
