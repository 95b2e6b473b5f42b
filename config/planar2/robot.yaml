# A second robot: a 2-DOF, 4-cable planar CDSM (not the paper's).  It exists to show that
# the stack runs any n-DOF, m-cable arm from config files alone (README, "Running another
# robot"); every value is chosen here, with its reason.  SI units throughout.
#
# Frames as in config/robot.yaml: base frame z up, gravity -z; both joint axes parallel to
# y, so the arm moves in the x-z plane (a vertical plane: gravity loads both joints).  Each
# link extends along its own -z: at q = 0 the arm hangs straight down from its bracket.
robot:
  name: planar_2dof_4cable
  gravity: [0.0, 0.0, -9.81]
  # Joint limits (links[].joint.limits), derived as the prototype's (config/robot.yaml):
  # * lower/upper: the path's range with its 0.15 rad initial offset (q1 -0.41 ... 0.55, q2
  #   -0.60 ... 0.84 rad; experiment.yaml) widened by 0.25 rad and rounded out to 0.05 rad,
  #   except q2's upper end: 0.95, 0.13 rad short of where joint 2's guides meet (+- 2 atan(0.6)
  #   = +-1.08 rad about q = 0, cables: routing), 0.11 rad over the path.  Held still anywhere
  #   in the box the arm stays force-closed with experiment.yaml's torque box (2, 1) N m to
  #   spare (least tension margin 130 N).
  # * velocity: cables 3-4 cross both joints with arms up to 0.069 and 0.058 m, so 0.6 and
  #   1.0 rad/s keep every cable under 0.1 m/s, half the slider speed at the (prototype's)
  #   motor's rated speed; 2.0x and 1.5x the path's fastest (0.30, 0.67 rad/s).
  # * acceleration: ~80 % of what the cables give one joint alone (22, 79 rad/s^2), at rest
  #   anywhere in the box, within [20, 500] N and the torque box above; the path needs
  #   <= 0.44 and 0.63 rad/s^2.  test/model/test_joint_limits.py checks these claims.
  links:
    - name: link_1
      joint:
        axis: y
        origin: {xyz: [0.0, 0.0, 0.0]}                     # joint 1 at the base origin
        limits: {lower: -0.70, upper: 0.80, velocity: 0.6, acceleration: 17.0}  # path -0.41 ... 0.55 rad
      # A 0.40 m aluminium tube of 2.5 kg, centre of mass half way down.
      mass: 2.5
      com: [0.0, 0.0, -0.20]
      # Slender rod about its centre: I_yy = m L^2 / 12 = 2.5 x 0.40^2 / 12; I_xx the same,
      # I_zz small (a tube about its axis); only I_yy acts in planar motion.
      inertia: {ixx: 0.03333, iyy: 0.03333, izz: 0.005}
    - name: link_2
      joint:
        axis: y
        origin: {xyz: [0.0, 0.0, -0.40]}                   # link 1 is 0.40 m long
        limits: {lower: -0.85, upper: 0.95, velocity: 1.0, acceleration: 62.0}  # path -0.60 ... 0.84 rad
      # A 0.30 m, 1.0 kg tube (centre at 0.15 m) plus a 0.5 kg tool at 0.24 m: 1.5 kg with
      # the centre of mass at (1.0 x 0.15 + 0.5 x 0.24) / 1.5 = 0.18 m.
      mass: 1.5
      com: [0.0, 0.0, -0.18]
      # About that centre: the tube's 1.0 x 0.30^2 / 12 + 1.0 x 0.03^2 and the tool's
      # 0.5 x 0.06^2 = 0.0102 kg m^2.
      inertia: {ixx: 0.0102, iyy: 0.0102, izz: 0.0015}
  viscous_friction:
    # F of (1): 0.3 N m s/rad, smaller bearings than the prototype's 0.5; one coefficient
    # for both joints (the paper's shared pi entry).
    coefficients: [0.3, 0.3]
    parameters: shared
  end_effector:
    # The tool point at the tip of link 2, its axis along the link.
    link: link_2
    xyz: [0.0, 0.0, -0.30]
    approach_axis: [0.0, 0.0, -1.0]

cables:
  friction_coefficient: 0.2        # mu of (A4): steel rope on steel guides, as the prototype
  tension_bounds:
    # tau_min keeps every cable taut with margin over load-cell noise (as the prototype);
    # tau_max = 500 N: a motor torque D tau_max = 0.32 N m, a quarter of the drive's limit,
    # and more than this light arm needs (the closure test shows the margin).
    min: 20.0
    max: 500.0
  # 5e4 N/m per cable: the prototype's ~1 m of 2 mm steel wire rope (the plant only).
  stiffness: 5.0e4
  # The prototype's rope and terminations (config/robot.yaml): at most a 1000 N tension trip.
  breaking_load: 2000.0
  # Routing: two antagonistic pairs (the smallest fully constrained set for n = 2 is
  # m = n + 1 = 3; 4 keeps every joint's pair symmetric).  Point 1 of each cable leaves
  # its drive's load-cell pulley 0.25 m above joint 1; the cable then crosses joint k
  # between a guide on the parent (just before the joint) and one on the child (just
  # after), at radius r_1 = 0.06 m / r_2 = 0.05 m from the axis and 0.6 r_k along the link
  # (as the prototype), placed symmetrically about q = 0, the middle of the path's range
  # (experiment.yaml), so no cable sweeps across a joint axis along the path.
  # Cables 1-2 end on link 1 (one each side of joint 1); cables 3-4 cross joint 1 and end
  # on link 2.  Cable 3 passes joint 1 on +x and joint 2 on -x, cable 4 the reverse: of
  # the two side patterns for cables 3-4 this one has the larger tension margin along the
  # path for the torque box of experiment.yaml (155 N; each cable on one side at both
  # joints: 145 N); test/sim/test_planar2.py checks force closure along the whole path.
  # Each cable runs in its own plane y = -0.03 ... 0.03 m.
  routing:
    - name: cable_1
      points:
        - {body: base, xyz: [0.08, -0.03, 0.25]}
        - {body: base, xyz: [0.06, -0.03, 0.036]}
        - {body: link_1, xyz: [0.06, -0.03, -0.036]}
        - {body: link_1, xyz: [0.06, -0.03, -0.20]}
    - name: cable_2
      points:
        - {body: base, xyz: [-0.08, -0.01, 0.25]}
        - {body: base, xyz: [-0.06, -0.01, 0.036]}
        - {body: link_1, xyz: [-0.06, -0.01, -0.036]}
        - {body: link_1, xyz: [-0.06, -0.01, -0.20]}
    - name: cable_3
      points:
        - {body: base, xyz: [0.08, 0.01, 0.25]}
        - {body: base, xyz: [0.06, 0.01, 0.036]}
        - {body: link_1, xyz: [0.06, 0.01, -0.036]}
        - {body: link_1, xyz: [-0.05, 0.01, -0.37]}
        - {body: link_2, xyz: [-0.05, 0.01, -0.03]}
        - {body: link_2, xyz: [-0.05, 0.01, -0.15]}
    - name: cable_4
      points:
        - {body: base, xyz: [-0.08, 0.03, 0.25]}
        - {body: base, xyz: [-0.06, 0.03, 0.036]}
        - {body: link_1, xyz: [-0.06, 0.03, -0.036]}
        - {body: link_1, xyz: [0.05, 0.03, -0.37]}
        - {body: link_2, xyz: [0.05, 0.03, -0.03]}
        - {body: link_2, xyz: [0.05, 0.03, -0.15]}

drive:
  # The prototype's ball-screw drives (Table 2 of the paper; config/robot.yaml), one per
  # cable: the same hardware on a smaller arm.
  lead: 0.6366e-3                  # D [m/rad] = 4 mm lead / 2 pi
  motor_inertia: 9.6e-6            # J_m [kg m^2]
  screw_inertia: 6.8e-6            # J_s [kg m^2]
  slider_mass: 0.386               # M_T [kg]
  slider_damping: 30.0             # C_T [N s/m]: linear guide with preload (as the prototype)
  torque_limit: 1.27               # rated torque of a 400 W servo motor [N m] (as the prototype)
