# The uncertainty set of the Monte-Carlo campaign (cdsm_core/sim/uncertainty.py, `cdsm campaign`).
# Each realisation draws every range below uniformly from its own seed and applies it to copies
# of robot.yaml and plant.yaml; the controllers keep the nominal robot.yaml.  [low, high]; SI.
uncertainty:
  links:
    # Table 2's masses, centres of mass and I_yy come from CAD; +-20 % covers cabling, fasteners
    # and the motor brackets CAD leaves out.
    mass_factor: [0.8, 1.2]
    com_factor: [0.8, 1.2]
    inertia_factor: [0.8, 1.2]
    # A charging plug with its cable stub weighs 0.3-1 kg; 0 is the bare tool (0-1 kg).
    payload_mass: [0.0, 1.0]
  kinematics:
    # Machining/assembly tolerance of the joint bores and the plug mount: +-1 mm in the plane
    # per joint origin (link lengths as built) and for the tool point; the controllers' nominal
    # kinematics do not know it, so the plug error at P2 is real.
    joint_offset: 1.0e-3
    # Mounting tolerance of eyelets, guides and pulleys, as plant.yaml (+-3 mm), drawn anew
    # for every realisation.
    attachment_offset: 3.0e-3
  cables:
    # Steel rope on steel guides, dry to lightly greased: 0.15-0.35 (the controllers keep the
    # paper's 0.2), with the friction following the sliding direction (plant.py).
    capstan_friction: [0.15, 0.35]
    # Smooth sign of the sliding speed tanh(v/v_s): the cables slide at ~2-40 mm/s on the path;
    # 5 mm/s keeps the slope mu phi T r^2 / v_s inside RK4's limit at the 0.25 ms substep on the
    # light joint 3 (1 mm/s would need a 4x finer substep).
    stiction_speed: 5.0e-3
    # Dyneema/steel rope of 1-2 mm over the 0.5-1 m free lengths: 2e4-1e5 N/m.
    stiffness: [2.0e4, 1.0e5]
  joints:
    # Seal friction varies with temperature and wear: +-30 % on the nominal 0.5 N m s/rad.
    viscous_factor: [0.7, 1.3]
    # Sealed bearings and the cable guides' own drag: 0-0.5 N m per joint (the nominal model has none).
    coulomb_torque: [0.0, 0.5]
  drives:
    # Rotor, screw and slider inertia from the catalogue +-20 % (couplings, the load cell).
    rotor_inertia_factor: [0.8, 1.2]
    # Linear-guide preload damping +-20 %.
    slider_damping_factor: [0.8, 1.2]
  sensors:
    # Joint encoder read-out noise, 0.3-1 count sigma around plant.yaml's 0.5.
    joint_noise_counts: [0.3, 1.0]
    # Load cell noise 0.1-0.5 N sigma around plant.yaml's 0.3 N (transmitter and cabling).
    load_cell_noise: [0.1, 0.5]
  calibration:
    # Drawn per device from a stream of their own (the other draws of a seed are as without
    # them). The controllers know none of these: they take the load cells, encoders, lead and
    # torque constant at their nominal values.
    # Strain-gauge load cells of ~1 kN: zero drift 0.1-0.3 % of full scale with temperature
    # and mounting, +-3 N.
    load_cell_bias: [-3.0, 3.0]
    # Gain error after calibration +-0.5 %, and a cable that pulls a few degrees off the cell's
    # axis reads low by 1 - cos: biased low, [0.98, 1.005].
    load_cell_scale: [0.98, 1.005]
    # A servo motor's torque constant falls as its magnets warm (NdFeB ~ -0.1 %/K; a motor
    # 40-60 K over ambient gives 4-6 % less), and the drive's current loop is calibrated
    # cold: biased low, [0.94, 1.0].
    torque_constant: [0.94, 1.0]
    # Lead accuracy of a ground ball screw (C5-C7: <= 0.05 mm over 300 mm) is negligible; the
    # screw's and the coupling's axial compliance under load make the effective lead +-0.5 %.
    screw_lead_factor: [0.995, 1.005]
    # Homing of the joint encoders against a reference mark, +-1 mrad per joint.
    encoder_zero_offset: [-1.0e-3, 1.0e-3]
  loop:
    # The graph's measured floor 1.4 ms (plant.yaml) +-0.2 ms and up to 2 ms with a busier host.
    delay: [1.2e-3, 2.0e-3]
    # Half-normal tail sigma 0.4-1.2 ms around the fitted 0.8 ms.
    jitter: [0.4e-3, 1.2e-3]
    # Up to 1 % of commands lost (none measured on the graph; a fieldbus with retries loses less).
    loss: [0.0, 0.01]
  # The paper starts 0.15 rad off the path on every joint; 0.1-0.2 rad around it.
  initial_offset: [0.10, 0.20]
  seeds:
    # Disjoint ranges (the schema refuses overlapping ones): tuning sees only `training`;
    # every reported figure comes from `held_out`.
    training: {start: 0, count: 1000}
    held_out: {start: 100000, count: 1000}
