# Gains chosen by `cdsm campaign --stage tune` (cdsm_core/sim/tuning.py): for each law the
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
    - 19.33272615380708
    - 19.33272615380708
    - 19.33272615380708
    K_D:
    - 10.814203772546332
    - 2.1628407545092663
    - 0.16221305658819496
    K_pi:
    - 0.07522114416614982
    - 0.15044228833229964
    - 0.6017691533291986
    - 0.007522114416614982
    - 0.030088457666459928
    - 1.6548651716552962
    - 1.9557497483198953
    - 0.007522114416614982
    - 0.3008845766645993
    - 39.11499496639791
    - 9.628306453267177
    - 0.007522114416614982
    - 0.007522114416614982
    rho: 1.9621773256079371
    epsilon1: 0.9044626973061005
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
    - 3.964556749112329
    - 3.964556749112329
    - 3.964556749112329
    K_D:
    - 58.275479296782954
    - 11.65509585935659
    - 0.8741321894517443
    K_pi:
    - 0.17442907935340765
    - 0.3488581587068153
    - 1.3954326348272612
    - 0.017442907935340764
    - 0.06977163174136305
    - 3.8374397457749683
    - 4.535156063188599
    - 0.017442907935340764
    - 0.6977163174136306
    - 90.70312126377198
    - 22.32692215723618
    - 0.017442907935340764
    - 0.017442907935340764
    lambda: 0.5
    beta0: 0.011449763348341212
    beta: 0.01
    epsilon2: 1.079900137220581
    zeta_hat0: 0.6048728745703007
    zeta_min: 0.0
    zeta_max: 1.2097457491406014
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
    - 77.27618826961717
    - 15.455237653923433
    - 1.5455237653923435
    K_I:
    - 315.6090866681492
    - 63.12181733362984
    - 6.3121817333629835
    K_D:
    - 99.00162609822897
    - 19.800325219645792
    - 1.4850243914734345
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
    - 397.4472538846346
    - 79.48945077692693
    - 7.948945077692692
    K_D:
    - 105.23259599279365
    - 21.04651919855873
    - 1.5784889398919046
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
    - 19.55414326165726
    - 19.55414326165726
    - 19.55414326165726
    K_D:
    - 15.602498836947456
    - 3.120499767389491
    - 0.23403748255421183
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
    rho: 0.3294668900472876
    epsilon1: 1.0200784087137504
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
    - 19.673535782657964
    - 19.673535782657964
    - 19.673535782657964
    K_D:
    - 10.908445851923547
    - 2.1816891703847094
    - 0.1636266877788532
    K_pi:
    - 0.05266474828701272
    - 0.10532949657402545
    - 0.4213179862961018
    - 0.005266474828701273
    - 0.02106589931480509
    - 1.15862446231428
    - 1.3692834554623308
    - 0.005266474828701273
    - 0.2106589931480509
    - 27.385669109246614
    - 6.741087780737629
    - 0.005266474828701273
    - 0.005266474828701273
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
