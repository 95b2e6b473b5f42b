# A robot nobody here designed: CASPR's "Example_2R_planar_XZ", a 2-link, 4-cable planar arm
# from the model library of CASPR (Lau et al., "CASPR: a comprehensive cable-robot analysis and
# simulation platform for the research community", IEEE/RSJ IROS 2016), written out as a cdsm
# robot config.  Source: https://github.com/darwinlau/CASPR, commit a6971eeb65c4 (2024-03-09),
# data/model_config/models/examples/Example_2R_planar_XZ/Example_2R_planar_XZ_bodies.xml
# (links) and ..._cables.xml (cable set "basic").  Every value below is the published one
# unless its comment says why not; what the published model does not have (joint rates,
# cable stiffness, drives) is stated with its reason.  Nobody tuned gains for this arm:
# config/caspr2r/controllers.yaml is `cdsm gains`' output.
#
# Frames as in CASPR's model: base frame z up, gravity -z (CASPR's SystemModel.GRAVITY_CONSTANT
# 9.81 along -z of frame 0); both joints R_Y (rotation about y, the same right-hand sense as
# cdsm's axis: y), so the arm moves in the x-z plane.  Each link extends along its own +z: at
# q = 0 the arm stands straight up, an inverted double pendulum the cables hold.
robot:
  name: caspr_2r_planar_xz
  gravity: [0.0, 0.0, -9.81]
  # Joint limits: CASPR states q_min/q_max = -+3.1416 rad (no rates), a kinematic range, not
  # where its cables hold the arm.  Here (test/model/test_caspr2r.py checks each claim):
  # * lower/upper: the path with its initial offset (experiment.yaml: q 0 ... 0.15 rad on
  #   both joints) widened to -0.35 ... 0.40 / -0.40 ... 0.45 rad; held still anywhere in that
  #   box the arm stays force-closed within [10, 100] N with the experiment's torque box
  #   (least tension margin 14 N).
  # * velocity: cables 2 and 4 run straight from the base to link 2 (CASPR's routing) and
  #   cross both joints at arms up to 1.5 and 0.75 m, so 0.045 rad/s on both joints keeps
  #   every cable under 0.1 m/s, config/planar2/robot.yaml's bound (the drums below wind up
  #   to 1.7 m/s, drive: rule 3); 1.2x the path's fastest (0.0375 rad/s).
  # * acceleration: ~80 % of what the cables give one joint alone (200, 570 rad/s^2), at rest
  #   anywhere in the box, within [10, 100] N and the torque box: the links weigh 0.1 kg.
  links:
    - name: link_1
      joint:
        axis: y                                            # CASPR joint type R_Y
        origin: {xyz: [0.0, 0.0, 0.0]}                     # parent 0, location 0 0 0
        limits: {lower: -0.35, upper: 0.40, velocity: 0.045, acceleration: 160.0}
      mass: 0.1                                            # <mass>0.1</mass>
      com: [0.0, 0.0, 0.5]                                 # <com_location>0.0 0.0 0.5</com_location>
      # CASPR's <inertia ref="com">: Ixx = Izz = 0.083333, Iyy = 0 (products 0).  Only Iyy acts
      # in planar motion about y: the published link moves as a point mass at its centre.
      # cdsm's loader needs a positive-definite inertia, so Iyy = 1e-6 kg m^2: 4e-5 of the
      # link's m c^2 = 0.025 kg m^2 about its joint, far below anything the loop resolves.
      inertia: {ixx: 0.083333, iyy: 1.0e-6, izz: 0.083333}
    - name: link_2
      joint:
        axis: y
        origin: {xyz: [0.0, 0.0, 1.0]}                     # parent 1, location 0 0 1.0 (link 1's end_location)
        limits: {lower: -0.40, upper: 0.45, velocity: 0.045, acceleration: 460.0}
      mass: 0.1
      com: [0.0, 0.0, 0.5]
      inertia: {ixx: 0.083333, iyy: 1.0e-6, izz: 0.083333}      # as link_1
  viscous_friction:
    # CASPR's model has no joint friction; F of (1) must be positive for the laws' regressor
    # column and for (24), so a small 0.01 N m s/rad (light bearings on a 0.1 kg arm: ~1 % of
    # the drives' reflected damping on these arms) for both joints, the paper's shared entry.
    coefficients: [0.01, 0.01]
    parameters: shared
  end_effector:
    link: link_2
    xyz: [0.0, 0.0, 1.0]                                   # link 2's end_location

cables:
  # CASPR's <cable_ideal>: no friction and no guides (each cable is one straight segment from
  # the base to the link), so the capstan friction mu of (A4) has nothing to wrap on: 0.
  friction_coefficient: 0.0
  tension_bounds: {min: 10.0, max: 100.0}                  # <force_min>10.0, <force_max>100
  # CASPR's ideal cables are rigid; the plant needs a stiffness, and it is ours to choose with
  # the drives (drive: rule 4): k = omega_c^2 m_r = 35^2 x 0.320 = 390 N/m, an extension
  # spring in series with each rope at its drum (0.39 N/mm, 26 cm at tau_max; the rope's own
  # ~5e4 N/m in series changes k by <1 %).
  stiffness: 390.0
  breaking_load: 2000.0            # the prototype's rope and terminations (config/robot.yaml)
  # Routing: cable set "basic", attachment_reference="com": a link's attachment location is
  # relative to that link's centre of mass (CASPR's CableAttachmentPoint: r_GA = r_A), so
  # CASPR's (0.1, 0, 0.3) on link k is (0.1, 0, 0.5 + 0.3) = (0.1, 0, 0.8) in link k's joint
  # frame; the base's centre is its origin.  Cables 1 and 3 end on link 1, cables 2 and 4
  # run straight from the base to link 2 (they cross both joints).
  routing:
    - name: cable_1
      points:
        - {body: base, xyz: [0.5, 0.0, 0.0]}
        - {body: link_1, xyz: [0.1, 0.0, 0.8]}
    - name: cable_2
      points:
        - {body: base, xyz: [1.5, 0.0, 0.0]}
        - {body: link_2, xyz: [0.1, 0.0, 0.8]}
    - name: cable_3
      points:
        - {body: base, xyz: [-0.5, 0.0, 0.0]}
        - {body: link_1, xyz: [-0.1, 0.0, 0.8]}
    - name: cable_4
      points:
        - {body: base, xyz: [-1.5, 0.0, 0.0]}
        - {body: link_2, xyz: [-0.1, 0.0, 0.8]}

drive:
  # CASPR's example has no actuators: choosing them is ours.  One capstan drum per cable,
  # directly on the prototype's motor (the only characterised one, config/robot.yaml), in
  # cdsm's drive model (8)-(9) as D = the drum radius, J_s = the drum, M_T = 0 (no slider).
  # Sized by four rules, in this order (test/model/test_caspr2r.py recomputes each):
  # 1. Drives no heavier, against the arm, than on a robot whose gains were tuned by hand:
  #    the drives' inertia through the cables, J diag(m_r) J^T, on the arm's M(q): largest
  #    eigenvalue of M^-1 J diag(m_r) J^T along the path (with its 0.05 rad offset) at most
  #    19.3, config/planar2/'s (the prototype's is 7.3).  It is (omega_a / omega_c)^2, the
  #    arm-on-cable mode omega_a = sqrt(lambda_max(M^-1 k J J^T)) over the slider-cable mode
  #    omega_c = sqrt(k / m_r) that the tension loop is tuned to: above it the tension loop
  #    cannot hold a tension while the arm moves.  The prototype's ball screw here: 2300
  #    (every law tripped the drives within 2.4-3.7 s), a 4 mm/rad lead: 80 (PID tripped).
  #    This arm: lambda_max(M^-1 J J^T) = 56.8 1/kg, so m_r <= 0.34 kg, and with J_m alone
  #    D >= sqrt(J_m / 0.34) = 5.3 mm: D = 5.5 mm, m_r = 0.320 kg, 18.2.
  # 2. Motor torque D tau_max = 0.55 N m covers tau_max = 100 N with 2.3x to the rated
  #    1.27 N m (at least 2x; the prototype's 2.5x), the rest for accelerating the drum.
  # 3. Cable speed: 314 rad/s rated (3000 rpm) x D = 1.7 m/s, 24x the path's fastest cable
  #    (0.071 m/s): the joint velocity limits (above) are the arm's, not the drive's.
  # 4. The slider-cable mode where the prototype's is, omega_c = sqrt(k / m_r) = 35 rad/s
  #    (cables: stiffness): the 4 ms tension loop's rules (K_s, Lambda1, the sampled active
  #    damper, starting_gains.py) were tuned there; a light drum on the 5e4 N/m rope would
  #    put it at 395 rad/s, past what a 250 Hz loop samples (2 zeta omega_c T = 2.2 > 2).
  lead: 5.5e-3                     # D [m/rad]: drum radius (rule 1)
  motor_inertia: 9.6e-6            # J_m [kg m^2]: the prototype's 400 W servo motor
  screw_inertia: 7.8e-8            # J_s [kg m^2]: the drum, aluminium, 5.5 mm radius x 20 mm
  slider_mass: 0.0                 # M_T [kg]: no slider, the cable winds on the drum
  # C_T [N s/m]: bearing losses at the prototype's damping ratio of the slider-cable mode,
  # 30 / (2 sqrt(5e4 x 40.9)) = 0.0105: 0.0105 x 2 sqrt(390 x 0.320)
  slider_damping: 0.24
  torque_limit: 1.27               # rated torque of the 400 W servo motor [N m] (rule 2)
