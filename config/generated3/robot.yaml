# The generated family's 3-link, 6-cable planar arm (cdsm_core/model/generated.py,
# generated_config(3)), written out as a robot config so that `cdsm sim` and `cdsm gains` take
# it like any other: 0.4 m links of 2 kg (a 1.2 m, 6 kg arm) hanging in the x-z plane, an
# antagonistic cable pair per link through guides at 0.05 m from every joint it crosses, the
# prototype's rope and drives.  The reasons for each value (joint limits above all) are in
# that module's docstring; test/control/test_starting_gains.py checks this file against it.
# Nobody tuned gains for this arm: config/generated3/controllers.yaml is `cdsm gains`' output.
robot:
  name: generated_3
  gravity: [0.0, 0.0, -9.81]
  links:
  - name: link_1
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, 0.0]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.5716619504750294, acceleration: 5.0}
    mass: 2.0
    com: [0.0, 0.0, -0.19999999999999998]
    inertia: {ixx: 0.02666666666666666, iyy: 0.02666666666666666, izz: 0.002666666666666666}
  - name: link_2
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.39999999999999997]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.5716619504750294, acceleration: 5.0}
    mass: 2.0
    com: [0.0, 0.0, -0.19999999999999998]
    inertia: {ixx: 0.02666666666666666, iyy: 0.02666666666666666, izz: 0.002666666666666666}
  - name: link_3
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.39999999999999997]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.5716619504750294, acceleration: 5.0}
    mass: 2.0
    com: [0.0, 0.0, -0.19999999999999998]
    inertia: {ixx: 0.02666666666666666, iyy: 0.02666666666666666, izz: 0.002666666666666666}
  viscous_friction:
    coefficients: [0.2, 0.2, 0.2]
    parameters: shared
  end_effector:
    link: link_3
    xyz: [0.0, 0.0, -0.39999999999999997]
cables:
  friction_coefficient: 0.2
  tension_bounds: {min: 10.0, max: 500.0}
  stiffness: 50000.0
  breaking_load: 2000.0
  routing:
  - name: cable_1a
    points:
    - body: base
      xyz: [0.05, 0.0, 0.03]
    - body: link_1
      xyz: [0.05, 0.0, -0.03]
  - name: cable_1b
    points:
    - body: base
      xyz: [-0.05, 0.002, 0.03]
    - body: link_1
      xyz: [-0.05, 0.002, -0.03]
  - name: cable_2a
    points:
    - body: base
      xyz: [0.05, 0.004, 0.03]
    - body: link_1
      xyz: [0.05, 0.004, -0.03]
    - body: link_1
      xyz: [0.05, 0.004, -0.37]
    - body: link_2
      xyz: [0.05, 0.004, -0.03]
  - name: cable_2b
    points:
    - body: base
      xyz: [-0.05, 0.006, 0.03]
    - body: link_1
      xyz: [-0.05, 0.006, -0.03]
    - body: link_1
      xyz: [-0.05, 0.006, -0.37]
    - body: link_2
      xyz: [-0.05, 0.006, -0.03]
  - name: cable_3a
    points:
    - body: base
      xyz: [0.05, 0.008, 0.03]
    - body: link_1
      xyz: [0.05, 0.008, -0.03]
    - body: link_1
      xyz: [0.05, 0.008, -0.37]
    - body: link_2
      xyz: [0.05, 0.008, -0.03]
    - body: link_2
      xyz: [0.05, 0.008, -0.37]
    - body: link_3
      xyz: [0.05, 0.008, -0.03]
  - name: cable_3b
    points:
    - body: base
      xyz: [-0.05, 0.01, 0.03]
    - body: link_1
      xyz: [-0.05, 0.01, -0.03]
    - body: link_1
      xyz: [-0.05, 0.01, -0.37]
    - body: link_2
      xyz: [-0.05, 0.01, -0.03]
    - body: link_2
      xyz: [-0.05, 0.01, -0.37]
    - body: link_3
      xyz: [-0.05, 0.01, -0.03]
drive:
  lead: [0.0006366, 0.0006366, 0.0006366, 0.0006366, 0.0006366, 0.0006366]
  motor_inertia: 9.6e-06
  screw_inertia: 6.8e-06
  slider_mass: 0.386
  slider_damping: 30.0
  torque_limit: 1.27
