# Controller gains (Lou et al. 2021, Tables 3 and 4), SI units.
#
# Each law keeps the published values verbatim under `paper:` (ignored by the parser, kept
# for reference); the values actually used are retuned for the modelled robot where it
# needs it, each with its reason.  Facts of the modelled prototype behind the retuning
# (config/robot.yaml, experiment path):
#   * diag M(q) ~ [3.1, 0.72, 0.041] kg m^2, eigenvalues 0.032-3.7: joint 3 is 80x lighter
#     than joint 1, so one scalar gain cannot suit all joints;
#   * the low-level loop delivers tension with the slider-cable mode at ~35 rad/s
#     (reflected 40.9 kg on 5e4 N/m), damped to ~0.7 by active damping: the joint
#     velocity loop (K_D + robust gain)/M_ii must stay near 10 rad/s or lower;
#   * joint-torque headroom the cables (20-800 N) leave above the nominal torque along
#     the path, worst case per joint: [143, 28, 17] N m (LP, cdsm_core.model.closure style).
# Starting values come from a short search on a surrogate loop (rigid model, pi_hat(0) =
# 0.9 pi, 4 ms sampling, 35 rad/s / 0.7 tension lag); the lead's documented gain search on
# the full plant supersedes them.  These are the defaults for the default plant
# (config/plant.yaml).  `cdsm campaign`'s equal-budget tuning on the uncertainty set
# (config/uncertainty.yaml) scales them into bench/campaign/tuned_gains.yaml, which the
# campaign uses; they are not adopted here (`cdsm campaign --stage adopt` would write them
# in): on the default plant, whose capstan friction keeps its direction (it dissipates less
# than the set's sliding friction), tuned Theorem 1 trips the drives at 5.5 s (1028 N) and
# tuned PID oscillates (RMS ||q~|| 0.73 rad), while on the same plant with sliding friction
# they run 0.074 and 0.20 rad without a trip.

tension_distribution:
  # tau_ref of (TD) in cdsm_core/control/tension_distribution.py: constant low pretension, 80 N above
  # tau_min = 20 N so tension-tracking errors of tens of N never slacken a cable, yet low (the
  # paper's energy argument; less pretension leaking through pulley friction).
  reference: 150.0
  # Plan set-points 20 N above the hardware's tau_min = 20 N: the tension loop's tracking
  # error in the first 0.5 s (the 0.15 rad initial error makes mu jump at t = 0) reaches
  # ~20 N, and a measured tension must never fall below tau_min.
  tension_min: 40.0
  # d tau0_d/dt is a finite difference of 4 ms set-points; 10 ms filter keeps encoder noise
  # (amplified 250x by the difference) out of the low level's damping reference.
  rate_filter_time_constant: 0.01
  # capstan_mu: null  # null = the robot's mu (0.2, the paper's model); 0 ignores pulley friction

trajectory_acceptance:
  # What the high level accepts as a trajectory (cdsm_core/control/trajectory_acceptance.py):
  # every 4 ms sample inside robot.yaml's joint limits, and producible by input tensions this
  # far inside the tension distribution's bounds above ([40, 800] N: [140, 700] N).  100 N:
  # along the experiment path `cdsm report`'s torque box (10, 5, 2) N m, the room left for
  # feedback and model error, takes at most 99 N of tension either way (LP per sample), so an
  # accepted plan near that path leaves the feedback that box; the path keeps >= 266 N.
  tension_margin: 100.0
  # The trajectory publisher's largest start_delay (10 s): any delay it can be set to passes;
  # a start further ahead of the arrival is a clock mistake, refused.
  max_start_ahead: 10.0

theorem1:
  # `cdsm campaign`'s tuning scales these (one multiplier each, per-joint ratios kept): the
  # error dynamics, the damping, the adaptation speed (K_pi^-1) and the robust term's size and layer.
  tuning: [Lambda, K_D, K_pi, rho, epsilon1]
  paper:                       # Table 3, verbatim
    Lambda: [5, 5, 5]
    K_D: [5, 10, 5]
    K_pi: [2.0e3, 1.0e5, 5.0e4, 5.0e5, 5.0e5, 5.0e5, 5.0e5, 9.0e5, 9.0e4, 9.0e6, 5.0e6, 9.0e6, 3.0e4]
    rho: 130
    epsilon1: 0.04
    pi_hat0_factor: 0.9
  Lambda: [5.0, 5.0, 5.0]      # paper's value: q~ time constant 0.2 s, below the velocity loop
  # K_D scaled to the joint inertias for ~7 rad/s per joint (20/3.1, 4/0.72, (0.3+F 0.5)/0.041
  # ~ 20): Table 3's K_D_3 = 5 on 0.041 kg m^2 is ~120 rad/s, far above the 35 rad/s tension
  # loop (the surrogate loop goes unstable and infeasible with it, and already with [30, 6, 0.5]).
  K_D: [20.0, 4.0, 0.3]
  # K_pi: Table 3's values move pi_hat by ~1e-4 per second (|Phi^T sigma| ~ 1-10): no adaptation
  # in a 10 s run.  Here K_pi,i = max_j rms(Phi_ji)^2 / (K_D,j * 0.5 1/s) along the path (each
  # parameter's adaptation acts like an integral gain at most 0.5 K_D on any joint), floored at
  # 0.1 for columns the path barely excites (inertias, friction) and 1 for m_1 (never acts).
  K_pi: [0.1, 0.2, 0.8, 0.01, 0.04, 2.2, 2.6, 0.01, 0.4, 52.0, 12.8, 0.01, 0.01]  # 10x faster than the regressor-scaled start: tuned on the full plant
  # rho: Table 3's 130 N m exceeds the 17 N m of joint-3 headroom (an isotropic omega can point
  # along joint 3): infeasible demands.  rho/epsilon1 = 3250 N m s/rad inside the layer is ~8e4
  # rad/s on joint 3.  The binding limit is the linear gain rho/epsilon1, which adds to K_D on
  # every joint and so must stay ~K_D_3: rho/epsilon1 = 0.5.  (Theorem 1's rho >= ||eta|| then
  # holds only outside a 1 rad/s layer; inside, the error is UUB as Remark 2 says.)
  rho: 0.5
  # Boundary layer: rho/eps1 = 1.7 N m s/rad.  0.1 (rho/eps1 = 5, ~120 rad/s on joint 3) is too
  # thin for a delayed loop: with the command 3 ms late ||sigma_q|| sits inside the layer 32 %
  # of the run instead of 74 %, the set-points chatter at ~10 Hz and tension tracking after
  # 1 s goes 3 -> 17 N RMS.  0.3: 89 % inside, 2.9 N, RMS ||q~|| 0.045 rad either way.
  epsilon1: 0.3
  pi_hat0_factor: 0.9          # section 6.2.2
  # Longest dt any integral takes in one update: 2 samples.  After a controller stall the
  # first update sees dt = the whole gap; integrating it in one step is what made a 48 ms
  # stall diverge (the low level's integrators above all); 8 ms bridges ordinary jitter.
  max_dt: 0.008
  projection:                  # not in (19); keeps pi_hat in a box around nominal (see adaptive.py)
    enabled: true
    relative_width: 0.5        # +-50 % of |pi_i| ...
    absolute_width: 0.05       # ... + 0.05 (so near-zero parameters can still change sign)
    boundary_layer: 0.1        # smoothing layer: 10 % of the half width

theorem2:
  # tuning (`cdsm campaign`): error dynamics, damping, adaptation speed, the bound's cap (zeta_max
  # with zeta_hat(0)), its layer and the leakage: six multipliers.
  tuning: [Lambda, K_D, K_pi, zeta_max, epsilon2, beta0]
  paper:                       # Table 4, verbatim
    Lambda: [0.8, 0.8, 0.8]
    K_D: [5, 5, 5]
    K_pi: [2.0e1, 1.0e5, 0.5e4, 5.0e2, 5.0e1, 1.0e5, 1.0e4, 5.0e4, 3.0e2, 1.0e5, 1.0e5, 5.0e5, 2.0e2]
    lambda: 0.5
    beta0: 0.01
    beta: 0.01
    epsilon2: 0.04
    pi_hat0_factor: 0.9
    zeta_hat0: 15
  Lambda: [1.0, 1.0, 1.0]      # the largest alpha with (24) independent of F (1/2 < alpha <= 1); 0.8 was 15 % slower
  K_D: [20.0, 4.0, 0.3]        # same inertia-scaled reasoning as theorem1 (Table 4's 5 on joint 3: ~120 rad/s)
  K_pi: [0.1, 0.2, 0.8, 0.01, 0.04, 2.2, 2.6, 0.01, 0.4, 52.0, 12.8, 0.01, 0.01]  # as theorem1
  lambda: 0.5                  # paper's value (zeta_hat' = 2 ||sigma_q|| - 0.02 zeta_hat)
  beta0: 0.01                  # paper's value; sign is -beta0 (sigma-modification, see adaptive.py)
  beta: 0.01                   # paper's value
  # (20) is a linear gain zeta_hat^2/epsilon2 for small sigma: Table 4's 15^2/0.04 = 5600 N m s/rad
  # (worse than Theorem 1's).  epsilon2 = 2 with zeta_hat in [0, 1] caps that gain at 0.5, as rho/eps1.
  epsilon2: 2.0
  zeta_hat0: 0.5               # Table 4's 15 N m is beyond joint 3's 17 N m headroom once omega saturates
  zeta_min: 0.0
  zeta_max: 1.0                # Proj upper bound: the gain cap above
  pi_hat0_factor: 0.9
  max_dt: 0.008                # as theorem1: at most 2 samples integrated per update
  projection:
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

pid:
  # tuning (`cdsm campaign`): one multiplier per gain vector, as bench/tune_pid.py's grid.
  tuning: [K_P, K_I, K_D]
  # Section 6.2.4 gives no gains ("a well-tuned PID").  These come from the documented search
  # bench/tune_pid.py on the *nominal* plant (truth = the controllers' model: PID at its best),
  # 105 distinct runs in three passes, grid K_P = s_p base, K_D = s_d base, K_I = r_i K_P around the base
  # K_P = [150, 30, 3], K_D = [20, 4, 0.3]: the best run that keeps every cable inside
  # [20, 800] N is s_p = 1, s_d = 4, r_i = 8 1/s with RMS ||q~|| = 0.081 rad over the run.
  # Stiffer PIDs (s_p >= 1.5) reach 0.05-0.07 rad but slacken a cable in the first 0.5 s
  # (bench/RESULTS.md has the table).
  K_P: [150.0, 30.0, 3.0]
  K_I: [1200.0, 240.0, 24.0]
  K_D: [80.0, 16.0, 1.2]
  # anti-windup: |K_I int q~| <= the largest gravity torque along the path (+ margin) per joint
  integral_limit: [40.0, 25.0, 5.0]
  max_dt: 0.008                # as theorem1: at most 2 samples integrated per update
  # mu_limit: [143.0, 28.0, 17.0]   # optional clip of mu (N m); integration freezes while clipped

pd_gravity:
  # tuning (`cdsm campaign`): one multiplier per gain vector.
  tuning: [K_P, K_D]
  # PD plus gravity compensation from the nominal model (cdsm_core/control/pd_gravity.py), the
  # baseline of the next study; not in the paper, so no `paper:` values.  Principle: PID's K_P
  # and K_D unchanged (the same joint bandwidth, sqrt(K_P,i / M_ii) ~ [7.0, 6.5, 8.5] rad/s
  # with diag M ~ [3.1, 0.72, 0.041] kg m^2, and the same damping), so the two baselines differ
  # only in what holds gravity: the nominal g_hat(q) here, the integrator there.  Not tuned
  # on any run.
  K_P: [150.0, 30.0, 3.0]      # = pid.K_P
  K_D: [80.0, 16.0, 1.2]       # = pid.K_D

# The campaign's ablations of Theorem 1 (registry: theorem1_fixed, theorem1_no_robust): each is
# theorem1's section with one part switched off, so any difference is that part's credit.
theorem1_fixed:
  # tuning: theorem1's multipliers but the adaptation speed (off here).
  tuning: [Lambda, K_D, rho, epsilon1]
  # Slotine-Li with fixed parameters: adaptation off (K_pi^-1 = 0), pi_hat stays pi_hat(0).
  adaptation: false
  Lambda: [5.0, 5.0, 5.0]      # = theorem1
  K_D: [20.0, 4.0, 0.3]        # = theorem1
  K_pi: [0.1, 0.2, 0.8, 0.01, 0.04, 2.2, 2.6, 0.01, 0.4, 52.0, 12.8, 0.01, 0.01]  # unused (adaptation off)
  rho: 0.5                     # = theorem1
  epsilon1: 0.3                # = theorem1
  pi_hat0_factor: 0.9          # = theorem1
  max_dt: 0.008

theorem1_no_robust:
  # tuning: theorem1's multipliers but rho and epsilon1 (no robust term here).
  tuning: [Lambda, K_D, K_pi]
  # Theorem 1 without its robust term (52): rho = 0.
  Lambda: [5.0, 5.0, 5.0]      # = theorem1
  K_D: [20.0, 4.0, 0.3]        # = theorem1
  K_pi: [0.1, 0.2, 0.8, 0.01, 0.04, 2.2, 2.6, 0.01, 0.4, 52.0, 12.8, 0.01, 0.01]  # = theorem1
  rho: 0.0
  epsilon1: 0.3                # unused with rho = 0
  pi_hat0_factor: 0.9
  max_dt: 0.008
  projection:                  # = theorem1
    enabled: true
    relative_width: 0.5
    absolute_width: 0.05
    boundary_layer: 0.1

low_level:
  paper:                       # Table 3 (Table 4: "identical")
    Lambda1: [1, 1, 1, 1, 1, 1]
    K_s: [3, 3, 3, 3, 3, 3]
    K_r: [2, 2, 2, 2, 2, 2]
  # scaled: (58) with the correction scaled by D and active damping (cdsm_core/control/low_level.py);
  # printed: (58) verbatim, unstable at 4 ms (integral gain (K_s+1)/D ~ 6e3 1/s).
  form: scaled
  # In tension units the integral part of the loop has characteristic polynomial
  # s^2 + (K_s+1) s + (K_s+1) Lambda1: Table 3's gains give (s+2)^2, a 0.5 s correction.
  # K_s = 9, Lambda1 = 2.5 give (s+5)^2 (crossover ~10 rad/s, ~50 deg margin against the
  # damped 35 rad/s slider mode): 3x less tension error while the set-point moves.
  Lambda1: 2.5
  K_s: 30.0                    # tuned on the full plant: tracking RMS after 1 s 1.3-3 N (9: 2-5 N)
  K_r: 2.0                     # paper's value (the sgn term is a small robust integral)
  # c_a [N s/m]: damping ratio ~0.7 of the slider-cable mode, 2 * 0.7 * sqrt(5e4 * 40.9) ~ 2000
  # (c_a dt / m_r = 0.2 at 4 ms: well inside the sampled-damper stability limit of 2).
  active_damping: 2000.0
  # Damp the slider against the motion the set-point asks for, (D theta' - J^T q') - tau0_d'/k,
  # not against zero: k is the nominal cable stiffness (robot.yaml).  Without it the damping
  # fights every commanded tension change.
  damping_stiffness: 5.0e4
  # Longest dt the integrators Z and int zeta take in one update: 2 samples.  The tension
  # error that builds up while the drives hold through a stall would otherwise be integrated
  # over the whole gap in one step: with 50 ms, a 48 ms stall at t = 0.2 s drove Theorem 1
  # into a 1000 N trip; with 8 ms RMS ||q~|| stays within 5 % of the run without the stall.
  max_dt: 0.008
  friction_feedforward: false  # (9)'s viscous part, 30 N s/m x ~0.02 m/s ~ 0.6 N: left to the integral
