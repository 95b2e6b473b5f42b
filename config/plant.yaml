# The simulated hardware (cdsm_core/sim/plant.py): the truth the controllers do not know.
# Every value the paper leaves open is chosen here, with the reason next to it.  SI units.
plant:
  # Default run seed (sensor noise) when a caller passes none: any fixed value makes runs
  # reproducible; vary it for Monte-Carlo runs.
  seed: 1

  # The loop between the controllers and the drives (cdsm_core/sim/loop_model.py), as the
  # headless run models it; the ROS graph has the real one.  Defaults stand for what the
  # graph measures at the hardware (~/state command_latency; bench/RESULTS.md: sample ->
  # command at the hardware p50 1.75 ms, p99 2.84 ms) until measured figures replace them.
  loop:
    # Sample -> command at the drives, as the graph's hardware measures it (its command
    # receipts; `cdsm run`, 2-core VM, SCHED_FIFO, recording, nothing else running):
    # q01 1.45 ms, median 2.00, q90 2.47, q99 3.21, max 7.3 ms.  Modelled as the floor
    # (q01: the work and the three hops) plus a half-normal tail fitted to the median:
    # |N(0, 0.8 ms)| has median 0.54 ms, q90 1.32, q99 2.06 -> 1.99 / 2.77 / 3.46 ms in all.
    # bench/RESULTS.md has the soak's figures.
    delay: 1.4e-3
    # Random extra delay on top [s] (the scheduling noise): sigma of the half-normal.
    jitter: 0.8e-3
    # uniform: extra delay uniform on [0, jitter]; half_normal: |N(0, jitter^2)| (a tail).
    jitter_distribution: half_normal
    # Fraction of commands that never arrive (the drives keep the last one): none measured
    # (every sample but the run's last, still in flight, got its command).
    loss: 0.0
    # Controller stalls [{start: s, duration: s}]: the controllers skip every sample with
    # start <= t < start + duration; the drives hold through their supervisor.  None by default.
    stalls: []
    # Latency/loss random stream; null: derived from plant.seed (Monte-Carlo runs vary both).
    seed: null

  integration:
    # RK4 step inside the 4 ms cycle.  The stiffest mode of the arm on taut cables with free
    # rotors is ~24 Hz (omega = 152 rad/s; Plant.natural_frequencies along the experiment
    # path: 5.6 Hz slider-cable x3, 6.3, 8.5-8.9, 20.5-24.2 Hz).  0.25 ms gives omega h = 0.04,
    # 70x inside RK4's stability limit (2.8) and a phase error ~1e-7 per step; a finer step
    # only matters at slack/taut switches, whose kink RK4 resolves within one substep.
    substep: 2.5e-4
    # Longest interval over which M, C, g, J, l and dl/dq are frozen (evaluated once, at the
    # predicted midpoint).  One 4 ms control cycle: the arm moves ~1-2 mrad in it, so freezing
    # changes joint torques by ~0.1 N m (J' dq dt * tau0) at first order, and the midpoint
    # rule removes the first-order part.  Longer steps (a stalled node) are split.
    max_interval: 4.0e-3
    # ...and short enough that no joint turns more than 2 mrad in one interval at the speed at
    # the start of the step: the freezing error grows as (q' h)^2, so a fast motion (the arm
    # falling on slack cables at 3-4 rad/s) is split into ~8 intervals; the experiment's
    # <= 0.5 rad/s keeps one interval per cycle.
    max_angle: 2.0e-3

  truth:
    # Mounting tolerance of eyelets, guides and pulleys: each attachment point moves by an
    # independent uniform offset in [-3, +3] mm along both in-plane axes (x, z) -- a few mm;
    # off-plane offsets do not change planar torques to first order.
    attachment_offsets:
      range: 0.003
      # A fixed as-built robot for every run (so runs with different noise seeds compare the
      # same hardware); null draws the offsets from the run seed instead.
      seed: 2021
    # Capstan coefficient of the real pulleys/eyelets: steel rope on steel guides is
    # 0.15-0.3; 0.25 vs the controllers' 0.2 (the paper's value) is a 25 % model error.
    capstan_friction: 0.25
    # True joint viscous friction 0.6 vs the nominal 0.5 N m s/rad: 20 % error, typical of
    # seal friction that varies with temperature.
    viscous_friction: [0.6, 0.6, 0.6]
    # Smooth Coulomb joint friction tau_c tanh(q'/v_c); off by default (the paper models
    # only viscous friction).  0.3 N m would be typical of sealed bearings; v_c = 0.02 rad/s
    # keeps the tanh slope tau_c/v_c well inside the substep's stability.
    coulomb_friction:
      torque: [0.0, 0.0, 0.0]
      velocity_scale: 0.02
    # null: use the robot config's cables.stiffness (5e4 N/m); a list sets each cable's k.
    cable_stiffness: null
    # Internal cable damping while taut [N s/m]: 50 N s/m is 1.7 % of critical for the
    # 5.6 Hz slider-cable mode (2 sqrt(k M) = 2860 N s/m with 40.9 kg), the loss factor of
    # steel wire rope (1-3 %).
    cable_damping: [50.0, 50.0, 50.0, 50.0, 50.0, 50.0]
    # null: use the robot config's drive.slider_damping (C_T = 30 N s/m).
    slider_damping: null

  reset:
    # Static balance at reset: J_true(q0) tau0 = g(q0) with tau0 closest to `pretension`
    # inside [min_pretension, tension_max].  150 N per cable, the controllers' tension
    # reference (controllers.yaml), so the run starts from the hold the controllers would
    # keep (stiff enough, ~19 % of tension_max); the floor of 40 N is twice the
    # controllers' tau_min, so the first cycles cannot slacken a cable.
    pretension: 150.0
    min_pretension: 40.0

  sensors:
    joint_encoder:
      # 17-bit absolute encoders on the joint axes: 4.8e-5 rad per count.
      counts_per_rev: 131072
      # Read-out jitter of +-1 count (sigma 0.5 count); differenced over 4 ms it gives
      # ~0.017 rad/s velocity noise, as a fieldbus master sees it.
      noise_counts: 0.5
    motor_encoder:
      # 20-bit absolute encoder: the usual resolution of a 400 W AC servo motor.
      counts_per_rev: 1048576
      noise_counts: 0.0          # quantisation dominates a 20-bit encoder
      # Servo drives estimate speed from their own encoder far faster than the 4 ms bus
      # cycle; a 1 ms difference (4 substeps) gives 0.5 ms lag and 6e-3 rad/s quantisation.
      velocity_window: 1.0e-3
    load_cell:
      # S-type load cell + weight transmitter + NI 9923 (section 6.1): 0.1 N display
      # resolution and 0.3 N noise (0.03 % of a 1 kN range).
      resolution: 0.1
      noise: 0.3
