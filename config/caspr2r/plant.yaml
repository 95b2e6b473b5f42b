# The simulated CASPR 2R arm (config/caspr2r/robot.yaml; cdsm_core/sim/plant.py): the truth
# its controllers do not know.  The same kinds and sizes of model error and the same sensors as the prototype's
# config/plant.yaml (reasons there in full) and config/planar2/plant.yaml; only what depends
# on n = 2, m = 4 and the published model (no joint friction) changes.
plant:
  # Default run seed (sensor noise): any fixed value makes runs reproducible.
  seed: 1

  # The loop between the controllers and the drives: the graph's measured latency, as
  # config/plant.yaml (same nodes, same machine; a 2-DOF cycle computes no slower).
  loop:
    delay: 1.4e-3                  # floor of the measured sample -> drives latency [s]
    jitter: 0.8e-3                 # half-normal tail fitted to the measured median [s]
    jitter_distribution: half_normal
    loss: 0.0                      # none measured
    stalls: []                     # none by default
    seed: null                     # derived from plant.seed

  integration:
    # RK4 at 0.25 ms and configuration terms frozen over at most one 4 ms cycle or 2 mrad
    # of joint motion, as the prototype: the slider-cable mode is the prototype's 35 rad/s
    # and the arm on its 390 N/m cables moves at sqrt(lambda_max(M^-1 k J J^T)) ~ 150 rad/s
    # (robot.yaml, drive: rule 1), far inside RK4's stability at this step.
    substep: 2.5e-4
    max_interval: 4.0e-3
    max_angle: 2.0e-3

  truth:
    attachment_offsets:
      range: 0.003                 # +-3 mm mounting tolerance per in-plane coordinate
      seed: 2021                   # one fixed as-built robot for every run
    # CASPR's cables are single straight segments (no guide to wrap on), as the controllers'
    # model says (mu = 0): no capstan friction in the truth either.
    capstan_friction: 0.0
    # True joint viscous friction 0.012 vs the nominal 0.01 N m s/rad: the prototype's 20 %.
    viscous_friction: [0.012, 0.012]
    coulomb_friction:
      torque: [0.0, 0.0]   # off: the paper models only viscous friction
      velocity_scale: 0.02         # tanh scale if switched on [rad/s]
    cable_stiffness: null          # the robot config's 5e4 N/m
    # While taut on every cable: the prototype's damping ratio of the slider-cable mode,
    # 50 / (2 sqrt(5e4 x 40.9)) = 0.0175 (steel rope's 1-3 % loss factor), on this arm's
    # series spring and drum (robot.yaml): 0.0175 x 2 sqrt(390 x 0.320) = 0.39 N s/m.
    cable_damping: [0.39, 0.39, 0.39, 0.39]
    slider_damping: null           # the robot config's C_T

  reset:
    # Static balance at reset closest to 25 N per cable, the tension reference `cdsm gains`
    # derives (tau_min + 1/6 of [10, 100] N = 25 N); at least 20 N, twice tau_min.
    pretension: 25.0
    min_pretension: 20.0

  sensors:
    # The prototype's sensors: 17-bit joint encoders with +-1 count read-out jitter,
    # 20-bit motor encoders differenced over 1 ms, load cells of 0.1 N resolution and
    # 0.3 N noise.
    joint_encoder:
      counts_per_rev: 131072
      noise_counts: 0.5
    motor_encoder:
      counts_per_rev: 1048576
      noise_counts: 0.0
      velocity_window: 1.0e-3
    load_cell:
      resolution: 0.1
      noise: 0.3
