# Gains chosen by `cdsm campaign --stage tune` (cdsm_core/sim/tuning.py): for each law the
# best trial of its study in tuning.db (TPE + median pruning, 16 trials x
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
    - 3.525886735648029
    - 3.525886735648029
    - 3.525886735648029
    K_D:
    - 47.03668192891782
    - 9.407336385783564
    - 0.7055502289337673
    K_pi:
    - 0.07836037944580396
    - 0.15672075889160791
    - 0.6268830355664317
    - 0.007836037944580395
    - 0.03134415177832158
    - 1.723928347807687
    - 2.0373698655909025
    - 0.007836037944580395
    - 0.31344151778321583
    - 40.747397311818055
    - 10.030128569062907
    - 0.007836037944580395
    - 0.007836037944580395
    rho: 1.9141169244900598
    epsilon1: 0.4298987524933314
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
  trial: 9
  training_cost: 0.1168084035703644
  runs: 150
  multipliers:
    Lambda: 0.7051773471296058
    K_D: 2.351834096445891
    K_pi: 1.2761551272114828
    rho: 3.8282338489801195
    epsilon1: 1.4329958416444382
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
    - 3.4038035973625718
    - 3.4038035973625718
    - 3.4038035973625718
    K_D:
    - 57.94958797739043
    - 11.589917595478086
    - 0.8692438196608564
    K_pi:
    - 0.05562679227259263
    - 0.11125358454518526
    - 0.44501433818074104
    - 0.005562679227259263
    - 0.02225071690903705
    - 1.223789429997038
    - 1.4462965990874084
    - 0.005562679227259263
    - 0.22250716909037052
    - 28.925931981748167
    - 7.120229410891857
    - 0.005562679227259263
    - 0.005562679227259263
    lambda: 0.5
    beta0: 0.03220842166383746
    beta: 0.01
    epsilon2: 6.688151186693775
    zeta_hat0: 0.13034051055210855
    zeta_min: 0.0
    zeta_max: 0.2606810211042171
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
  trial: 8
  training_cost: 0.15291698581974933
  runs: 136
  multipliers:
    Lambda: 3.4038035973625718
    K_D: 2.8974793988695215
    K_pi: 1.7976948861254056
    zeta_max: 0.2606810211042171
    epsilon2: 3.3440755933468873
    beta0: 3.220842166383746
pid:
  section:
    tuning:
    - K_P
    - K_I
    - K_D
    K_P:
    - 148.1828945956565
    - 29.6365789191313
    - 2.96365789191313
    K_I:
    - 789.6868518932029
    - 157.93737037864057
    - 15.793737037864057
    K_D:
    - 99.15273072931073
    - 19.830546145862147
    - 1.487290960939661
    integral_limit:
    - 40.0
    - 25.0
    - 5.0
    max_dt: 0.008
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 12
  training_cost: 0.2656715029795387
  runs: 106
  multipliers:
    K_P: 0.9878859639710433
    K_I: 0.658072376577669
    K_D: 1.2394091341163842
pd_gravity:
  section:
    tuning:
    - K_P
    - K_D
    K_P:
    - 362.2086200252013
    - 72.44172400504026
    - 7.244172400504026
    K_D:
    - 21.314520715157826
    - 4.262904143031565
    - 0.3197178107273674
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 12
  training_cost: 0.2226827206581924
  runs: 136
  multipliers:
    K_P: 2.414724133501342
    K_D: 0.2664315089394728
theorem1_fixed:
  section:
    tuning:
    - Lambda
    - K_D
    - rho
    - epsilon1
    adaptation: false
    Lambda:
    - 13.369476817892128
    - 13.369476817892128
    - 13.369476817892128
    K_D:
    - 18.689632088549704
    - 3.7379264177099407
    - 0.2803444813282455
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
    rho: 0.7963783958872245
    epsilon1: 0.11593582696918088
    pi_hat0_factor: 0.9
    max_dt: 0.008
    tension_distribution:
      reference: 150.0
      tension_min: 40.0
      rate_filter_time_constant: 0.01
  trial: 13
  training_cost: 0.17984186198743293
  runs: 148
  multipliers:
    Lambda: 2.6738953635784255
    K_D: 0.9344816044274852
    rho: 1.592756791774449
    epsilon1: 0.3864527565639363
theorem1_no_robust:
  section:
    tuning:
    - Lambda
    - K_D
    - K_pi
    Lambda:
    - 19.57096278378345
    - 19.57096278378345
    - 19.57096278378345
    K_D:
    - 5.030165587952686
    - 1.0060331175905373
    - 0.07545248381929029
    K_pi:
    - 0.0596340521350805
    - 0.119268104270161
    - 0.477072417080644
    - 0.0059634052135080495
    - 0.023853620854032198
    - 1.311949146971771
    - 1.550485355512093
    - 0.0059634052135080495
    - 0.238536208540322
    - 31.00970711024186
    - 7.633158673290304
    - 0.0059634052135080495
    - 0.0059634052135080495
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
  trial: 12
  training_cost: 0.10898115216621612
  runs: 136
  multipliers:
    Lambda: 3.9141925567566904
    K_D: 0.2515082793976343
    K_pi: 1.6768942645970843
