# The simulated generated 6-link arm (cdsm_core/sim/plant.py): the truth its controllers do
# not know.  The same kinds and sizes of model error and the same sensors as the prototype's
# config/plant.yaml (reasons there in full) and config/planar2/plant.yaml; only what depends
# on n = 6, m = 12 changes.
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
    # of joint motion, as the prototype: softer cables (1.46e4 N/m) on lighter drives with
    # the prototype's slider-cable mode, and a lighter arm whose cable modes stay far inside
    # RK4's stability at this step.
    substep: 2.5e-4
    max_interval: 4.0e-3
    max_angle: 2.0e-3

  truth:
    attachment_offsets:
      range: 0.003                 # +-3 mm mounting tolerance per in-plane coordinate
      seed: 2021                   # one fixed as-built robot for every run
    capstan_friction: 0.25         # 25 % above the controllers' mu = 0.2
    # True joint viscous friction 0.24 vs the nominal 0.2 N m s/rad: the prototype's 20 %.
    viscous_friction: [0.24, 0.24, 0.24, 0.24, 0.24, 0.24]
    coulomb_friction:
      torque: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # off: the paper models only viscous friction
      velocity_scale: 0.02         # tanh scale if switched on [rad/s]
    cable_stiffness: null          # the robot config's 1.46e4 N/m
    # While taut on every cable: the prototype's damping ratio of the slider-cable mode,
    # 50 / (2 sqrt(5e4 x 40.9)) = 0.0175 (steel rope's 1-3 % loss factor), on this arm's
    # cables and drives (robot.yaml): 0.0175 x 2 sqrt(1.46e4 x 11.9) = 14.6 N s/m.
    cable_damping: [14.6, 14.6, 14.6, 14.6, 14.6, 14.6, 14.6, 14.6, 14.6, 14.6, 14.6, 14.6]
    slider_damping: null           # the robot config's C_T

  reset:
    # Static balance at reset closest to 90 N per cable, about the tension reference `cdsm
    # gains` derives (tau_min + 1/6 of [10, 500] N = 92 N); at least 20 N, twice tau_min.
    pretension: 90.0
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
