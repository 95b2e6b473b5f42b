# The paper's prototype: a 3-DOF, 6-cable CDSM for automatic EV charging (section 6.1).
# Values from Table 2 are marked [T2]; every other value is one the paper leaves open,
# chosen here and explained next to it.  SI units throughout.
#
# Frames: base frame z up, gravity -z.  The three joint axes are parallel to y (Table 2
# gives I_yy), so the arm moves in the x-z plane.  Each link frame O_k sits on joint k;
# a link extends along its own -z (Table 2's centres of mass lie at z ~ -0.15 m), so at
# q = 0 the arm hangs straight down from a wall or gantry bracket above the charging port.
robot:
  name: cdsm_3dof_ev_charger
  gravity: [0.0, 0.0, -9.81]
  # Joint limits (links[].joint.limits; the paper gives none), each derived from this arm:
  # * lower/upper: the experiment path's range with its 0.15 rad initial offset (q1 0.10 ...
  #   1.10, q2 -1.13 ... -0.86, q3 -1.25 ... -0.75 rad; config/experiment.yaml), widened by
  #   0.25 rad each way (room for tracking transients on top of the initial error) and rounded
  #   out to 0.05 rad.  That stays >= 0.21 rad short of where a joint's two guides meet (its
  #   mid-range angle +- 2 atan(0.6) = +-1.08 rad, cables: routing: there a cable's arm flips
  #   sign), and the arm held still anywhere in the box stays force-closed with `cdsm report`'s
  #   torque box (10, 5, 2) N m to spare (least tension margin 44 N, at the stretched-out
  #   corner (-0.15, -0.60, -0.45)).
  # * velocity 0.4 rad/s each: cables 5-6 cross all three joints with arms up to 0.24 m, so no
  #   cable runs faster than 0.095 m/s: under half the slider speed at the motor's rated speed
  #   (assumed 3000 rpm, a 400 W servo: 1.27 N m x 314 rad/s; x D = 0.2 m/s), the rest left to
  #   the tension loop.  1.7x the path's fastest joint (0.23 rad/s).
  # * acceleration: ~80 % of what the cables give one joint alone (4.8, 8.2, 50 rad/s^2), at
  #   rest anywhere in the box, within [20, 800] N and with the torque box above to spare (all
  #   three worst at that corner); the path needs <= 0.23 rad/s^2.  Joints accelerating
  #   together are not covered: the trajectory acceptance checks every sample's tensions.
  # test/model/test_joint_limits.py checks each of these claims.
  links:
    - name: link_1
      joint:
        axis: y
        origin: {xyz: [0.0, 0.0, 0.0]}                     # joint 1 at the base origin
        limits: {lower: -0.15, upper: 1.40, velocity: 0.4, acceleration: 3.8}   # path 0.10 ... 1.10 rad
      mass: 5.0581                                          # [T2]
      com: [0.069546, 0.0, -0.15156]                        # [T2] r_{1,C1}
      # I_yy [T2]; I_xx = I_yy and I_zz = 0.15 I_yy assumed for a long link (they do not act
      # in planar motion, only need to be physical).
      inertia: {ixx: 0.067485, iyy: 0.067485, izz: 0.0101228}
    - name: link_2
      joint:
        axis: y
        origin: {xyz: [0.0, 0.0, -0.40]}                   # link 1 length 0.40 m (assumed)
        limits: {lower: -1.40, upper: -0.60, velocity: 0.4, acceleration: 6.5}  # path -1.13 ... -0.86 rad
      mass: 4.7451                                          # [T2]
      com: [-0.073136, 0.0010443, -0.15226]                 # [T2]
      inertia: {ixx: 0.074783, iyy: 0.074783, izz: 0.0112175}
    - name: link_3
      joint:
        axis: y
        origin: {xyz: [0.0, 0.0, -0.40]}                   # link 2 length 0.40 m (assumed)
        limits: {lower: -1.55, upper: -0.45, velocity: 0.4, acceleration: 40.0} # path -1.25 ... -0.75 rad
      mass: 3.4377                                          # [T2]
      com: [0.055926, -0.0044049, -0.037974]                # [T2]
      inertia: {ixx: 0.025347, iyy: 0.025347, izz: 0.0038021}
  viscous_friction:
    # F of (1).  Not given in the paper; 0.5 N m s/rad is typical of a joint on ball bearings
    # with seals.  `shared` is the paper's pi_13 = F_ii: one coefficient for every joint.
    coefficients: [0.5, 0.5, 0.5]
    parameters: shared
  end_effector:
    # The charging plug: tool point 0.15 m along link 3's -z (assumed); its central axis
    # (approach_axis, link frame) defines the plug angle phi of section 6.2.1.
    link: link_3
    xyz: [0.0, 0.0, -0.15]
    approach_axis: [0.0, 0.0, -1.0]

cables:
  friction_coefficient: 0.2        # mu of (A4), as in the paper's experiment
  tension_bounds:
    # tau_min keeps every cable taut with margin over load-cell noise; tau_max keeps the motor
    # torque D tau_max = 0.51 N m well inside the drive's limit (below).
    min: 20.0
    max: 800.0
  # Cable elasticity for the simulated plant: 5e4 N/m per cable (~1 m of 2 mm steel
  # wire rope with its terminations); the controllers never use it.
  stiffness: 5.0e4
  # Minimum breaking load of one cable with its terminations: 2 mm 7x19 steel wire rope
  # breaks at ~2.2-2.6 kN, its swaged terminations hold ~90 % of that (assumed).  The
  # drives' tension trip (hardware_node tension_limit) may be at most half of it (safety
  # factor 2: the trip acts on a measured tension, and a cable must survive the overshoot
  # of one quick stop above it): 1000 N, the default 1.25 x tau_max.
  breaking_load: 2000.0
  # Routing (the paper gives 6 cables, 36 attachment points, 30 segments).  Point 1 of each
  # cable is where it leaves the load cell pulley (input tension tau0); the drive pulls the
  # cable in, so capstan friction lowers the tension away from point 1.
  # Joint k is crossed between a guide on the parent (just before the joint) and one on the
  # child (just after), at radius r_k = 0.08, 0.07, 0.06 m from the axis and 0.6 r_k along the
  # link, placed symmetrically about the joint's mid-range angle along the experiment path
  # (0.53, -1.07, -1.07 rad) so a cable never sweeps across the axis.
  # Cables 1-2 end on link 1, 3-4 on link 2, 5-6 on link 3; each cable runs in its own plane
  # y = -0.05 ... 0.05 m.  Which side (+x or -x) each cable passes each joint was chosen by
  # searching all 64 side patterns for the largest tension margin along the path
  # (test_model.py checks force closure along the whole path).
  routing:
    - name: cable_1
      points:
        - {body: base, xyz: [0.1, -0.05, 0.3]}
        - {body: base, xyz: [0.08, -0.05, 0.18]}
        - {body: base, xyz: [0.0933, -0.05, 0.001]}
        - {body: link_1, xyz: [0.08, -0.05, -0.048]}
        - {body: link_1, xyz: [0.08, -0.05, -0.15]}
        - {body: link_1, xyz: [0.08, -0.05, -0.25]}
    - name: cable_2
      points:
        - {body: base, xyz: [-0.1, -0.03, 0.3]}
        - {body: base, xyz: [-0.08, -0.03, 0.18]}
        - {body: base, xyz: [-0.0448, -0.03, 0.0819]}
        - {body: link_1, xyz: [-0.08, -0.03, -0.048]}
        - {body: link_1, xyz: [-0.08, -0.03, -0.15]}
        - {body: link_1, xyz: [-0.08, -0.03, -0.25]}
    - name: cable_3
      points:
        - {body: base, xyz: [0.08, -0.01, 0.18]}
        - {body: base, xyz: [0.0933, -0.01, 0.001]}
        - {body: link_1, xyz: [0.08, -0.01, -0.048]}
        - {body: link_1, xyz: [-0.0032, -0.01, -0.3184]}
        - {body: link_2, xyz: [0.07, -0.01, -0.042]}
        - {body: link_2, xyz: [0.07, -0.01, -0.15]}
    - name: cable_4
      points:
        - {body: base, xyz: [0.08, 0.01, 0.18]}
        - {body: base, xyz: [0.0933, 0.01, 0.001]}
        - {body: link_1, xyz: [0.08, 0.01, -0.048]}
        - {body: link_1, xyz: [-0.0705, 0.01, -0.4412]}
        - {body: link_2, xyz: [-0.07, 0.01, -0.042]}
        - {body: link_2, xyz: [-0.07, 0.01, -0.15]}
    - name: cable_5
      points:
        - {body: base, xyz: [-0.0448, 0.03, 0.0819]}
        - {body: link_1, xyz: [-0.08, 0.03, -0.048]}
        - {body: link_1, xyz: [-0.0705, 0.03, -0.4412]}
        - {body: link_2, xyz: [-0.07, 0.03, -0.042]}
        - {body: link_2, xyz: [-0.0028, 0.03, -0.3301]}
        - {body: link_3, xyz: [0.06, 0.03, -0.036]}
    - name: cable_6
      points:
        - {body: base, xyz: [-0.0448, 0.05, 0.0819]}
        - {body: link_1, xyz: [-0.08, 0.05, -0.048]}
        - {body: link_1, xyz: [-0.0032, 0.05, -0.3184]}
        - {body: link_2, xyz: [0.07, 0.05, -0.042]}
        - {body: link_2, xyz: [-0.0604, 0.05, -0.4353]}
        - {body: link_3, xyz: [-0.06, 0.05, -0.036]}

drive:
  # Ball-screw drives, (8)-(9).  [T2] unless noted.
  lead: 0.6366e-3                  # D [m/rad] = 4 mm lead / 2 pi [T2]
  motor_inertia: 9.6e-6            # J_m [kg m^2] [T2]
  screw_inertia: 6.8e-6            # J_s [kg m^2] [T2]
  slider_mass: 0.386               # M_T [kg] [T2]
  slider_damping: 30.0             # C_T [N s/m]: linear guide with preload (assumed)
  torque_limit: 1.27               # rated torque of a 400 W servo motor [N m] (assumed)
