# The generated family's 6-link, 12-cable planar arm (cdsm_core/model/generated.py,
# generated_config(6)), written out as a robot config so that `cdsm sim` and `cdsm gains` take
# it like any other: 0.2 m links of 1 kg (a 1.2 m, 6 kg arm) hanging in the x-z plane, an
# antagonistic cable pair per link through guides at 0.05 m from every joint it crosses.  Its
# drives and cable stiffness are not the family's (the prototype's): they are sized by
# config/caspr2r/robot.yaml's rules (drive: below says how).  The reasons for each value (joint limits above all) are in
# that module's docstring; test/control/test_starting_gains.py checks this file against it.
# Nobody tuned gains for this arm: config/generated6/controllers.yaml is `cdsm gains`' output,
# which warns that its modes of M^-1 W spread ~2900x (cdsm_core/control/starting_gains.py,
# "Where diagonal gains stop": what it runs like, and what a mass-shaped matrix gain did).
robot:
  name: generated_6
  gravity: [0.0, 0.0, -9.81]
  links:
  - name: link_1
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, 0.0]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.2858309752375147, acceleration: 5.0}
    mass: 1.0
    com: [0.0, 0.0, -0.09999999999999999]
    inertia: {ixx: 0.0033333333333333327, iyy: 0.0033333333333333327, izz: 0.00033333333333333327}
  - name: link_2
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.19999999999999998]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.2858309752375147, acceleration: 5.0}
    mass: 1.0
    com: [0.0, 0.0, -0.09999999999999999]
    inertia: {ixx: 0.0033333333333333327, iyy: 0.0033333333333333327, izz: 0.00033333333333333327}
  - name: link_3
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.19999999999999998]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.2858309752375147, acceleration: 5.0}
    mass: 1.0
    com: [0.0, 0.0, -0.09999999999999999]
    inertia: {ixx: 0.0033333333333333327, iyy: 0.0033333333333333327, izz: 0.00033333333333333327}
  - name: link_4
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.19999999999999998]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.2858309752375147, acceleration: 5.0}
    mass: 1.0
    com: [0.0, 0.0, -0.09999999999999999]
    inertia: {ixx: 0.0033333333333333327, iyy: 0.0033333333333333327, izz: 0.00033333333333333327}
  - name: link_5
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.19999999999999998]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.2858309752375147, acceleration: 5.0}
    mass: 1.0
    com: [0.0, 0.0, -0.09999999999999999]
    inertia: {ixx: 0.0033333333333333327, iyy: 0.0033333333333333327, izz: 0.00033333333333333327}
  - name: link_6
    joint:
      axis: y
      origin:
        xyz: [0.0, 0.0, -0.19999999999999998]
      limits: {lower: -0.5404195002705842, upper: 0.5404195002705842, velocity: 0.2858309752375147, acceleration: 5.0}
    mass: 1.0
    com: [0.0, 0.0, -0.09999999999999999]
    inertia: {ixx: 0.0033333333333333327, iyy: 0.0033333333333333327, izz: 0.00033333333333333327}
  viscous_friction:
    coefficients: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
    parameters: shared
  end_effector:
    link: link_6
    xyz: [0.0, 0.0, -0.19999999999999998]
cables:
  friction_coefficient: 0.2
  tension_bounds: {min: 10.0, max: 500.0}
  # k = omega_c^2 m_r = 35^2 x 11.9 = 1.46e4 N/m (drive: rule 4): the prototype's rope is 5e4;
  # ~3.4 m of it, or a spring in series
  stiffness: 1.46e+04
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
      xyz: [0.05, 0.004, -0.16999999999999998]
    - body: link_2
      xyz: [0.05, 0.004, -0.03]
  - name: cable_2b
    points:
    - body: base
      xyz: [-0.05, 0.006, 0.03]
    - body: link_1
      xyz: [-0.05, 0.006, -0.03]
    - body: link_1
      xyz: [-0.05, 0.006, -0.16999999999999998]
    - body: link_2
      xyz: [-0.05, 0.006, -0.03]
  - name: cable_3a
    points:
    - body: base
      xyz: [0.05, 0.008, 0.03]
    - body: link_1
      xyz: [0.05, 0.008, -0.03]
    - body: link_1
      xyz: [0.05, 0.008, -0.16999999999999998]
    - body: link_2
      xyz: [0.05, 0.008, -0.03]
    - body: link_2
      xyz: [0.05, 0.008, -0.16999999999999998]
    - body: link_3
      xyz: [0.05, 0.008, -0.03]
  - name: cable_3b
    points:
    - body: base
      xyz: [-0.05, 0.01, 0.03]
    - body: link_1
      xyz: [-0.05, 0.01, -0.03]
    - body: link_1
      xyz: [-0.05, 0.01, -0.16999999999999998]
    - body: link_2
      xyz: [-0.05, 0.01, -0.03]
    - body: link_2
      xyz: [-0.05, 0.01, -0.16999999999999998]
    - body: link_3
      xyz: [-0.05, 0.01, -0.03]
  - name: cable_4a
    points:
    - body: base
      xyz: [0.05, 0.012, 0.03]
    - body: link_1
      xyz: [0.05, 0.012, -0.03]
    - body: link_1
      xyz: [0.05, 0.012, -0.16999999999999998]
    - body: link_2
      xyz: [0.05, 0.012, -0.03]
    - body: link_2
      xyz: [0.05, 0.012, -0.16999999999999998]
    - body: link_3
      xyz: [0.05, 0.012, -0.03]
    - body: link_3
      xyz: [0.05, 0.012, -0.16999999999999998]
    - body: link_4
      xyz: [0.05, 0.012, -0.03]
  - name: cable_4b
    points:
    - body: base
      xyz: [-0.05, 0.014, 0.03]
    - body: link_1
      xyz: [-0.05, 0.014, -0.03]
    - body: link_1
      xyz: [-0.05, 0.014, -0.16999999999999998]
    - body: link_2
      xyz: [-0.05, 0.014, -0.03]
    - body: link_2
      xyz: [-0.05, 0.014, -0.16999999999999998]
    - body: link_3
      xyz: [-0.05, 0.014, -0.03]
    - body: link_3
      xyz: [-0.05, 0.014, -0.16999999999999998]
    - body: link_4
      xyz: [-0.05, 0.014, -0.03]
  - name: cable_5a
    points:
    - body: base
      xyz: [0.05, 0.016, 0.03]
    - body: link_1
      xyz: [0.05, 0.016, -0.03]
    - body: link_1
      xyz: [0.05, 0.016, -0.16999999999999998]
    - body: link_2
      xyz: [0.05, 0.016, -0.03]
    - body: link_2
      xyz: [0.05, 0.016, -0.16999999999999998]
    - body: link_3
      xyz: [0.05, 0.016, -0.03]
    - body: link_3
      xyz: [0.05, 0.016, -0.16999999999999998]
    - body: link_4
      xyz: [0.05, 0.016, -0.03]
    - body: link_4
      xyz: [0.05, 0.016, -0.16999999999999998]
    - body: link_5
      xyz: [0.05, 0.016, -0.03]
  - name: cable_5b
    points:
    - body: base
      xyz: [-0.05, 0.018000000000000002, 0.03]
    - body: link_1
      xyz: [-0.05, 0.018000000000000002, -0.03]
    - body: link_1
      xyz: [-0.05, 0.018000000000000002, -0.16999999999999998]
    - body: link_2
      xyz: [-0.05, 0.018000000000000002, -0.03]
    - body: link_2
      xyz: [-0.05, 0.018000000000000002, -0.16999999999999998]
    - body: link_3
      xyz: [-0.05, 0.018000000000000002, -0.03]
    - body: link_3
      xyz: [-0.05, 0.018000000000000002, -0.16999999999999998]
    - body: link_4
      xyz: [-0.05, 0.018000000000000002, -0.03]
    - body: link_4
      xyz: [-0.05, 0.018000000000000002, -0.16999999999999998]
    - body: link_5
      xyz: [-0.05, 0.018000000000000002, -0.03]
  - name: cable_6a
    points:
    - body: base
      xyz: [0.05, 0.02, 0.03]
    - body: link_1
      xyz: [0.05, 0.02, -0.03]
    - body: link_1
      xyz: [0.05, 0.02, -0.16999999999999998]
    - body: link_2
      xyz: [0.05, 0.02, -0.03]
    - body: link_2
      xyz: [0.05, 0.02, -0.16999999999999998]
    - body: link_3
      xyz: [0.05, 0.02, -0.03]
    - body: link_3
      xyz: [0.05, 0.02, -0.16999999999999998]
    - body: link_4
      xyz: [0.05, 0.02, -0.03]
    - body: link_4
      xyz: [0.05, 0.02, -0.16999999999999998]
    - body: link_5
      xyz: [0.05, 0.02, -0.03]
    - body: link_5
      xyz: [0.05, 0.02, -0.16999999999999998]
    - body: link_6
      xyz: [0.05, 0.02, -0.03]
  - name: cable_6b
    points:
    - body: base
      xyz: [-0.05, 0.022, 0.03]
    - body: link_1
      xyz: [-0.05, 0.022, -0.03]
    - body: link_1
      xyz: [-0.05, 0.022, -0.16999999999999998]
    - body: link_2
      xyz: [-0.05, 0.022, -0.03]
    - body: link_2
      xyz: [-0.05, 0.022, -0.16999999999999998]
    - body: link_3
      xyz: [-0.05, 0.022, -0.03]
    - body: link_3
      xyz: [-0.05, 0.022, -0.16999999999999998]
    - body: link_4
      xyz: [-0.05, 0.022, -0.03]
    - body: link_4
      xyz: [-0.05, 0.022, -0.16999999999999998]
    - body: link_5
      xyz: [-0.05, 0.022, -0.03]
    - body: link_5
      xyz: [-0.05, 0.022, -0.16999999999999998]
    - body: link_6
      xyz: [-0.05, 0.022, -0.03]
drive:
  # Sized by config/caspr2r/robot.yaml's rules (test/control/test_starting_gains.py recomputes
  # them), the prototype's motor and ball screw with another lead:
  # 1. drive-to-arm inertia, lambda_max(M^-1 J diag(m_r) J^T) along the path with its offset,
  #    at most config/planar2/'s 19.3: with the prototype's 0.6366 mm/rad it is 52 (PID tripped
  #    the drives at 3.8 s, tension 647 N over 625 N, the distal joints 4-6 swinging up while the
  #    tensions lagged their set-points by ~20 N), so m_r <= 15.1 kg and a lead >= 6.6 mm;
  # 2. rated torque >= 2 x D tau_max (500 N): a lead <= 8.0 mm.  7.5 mm: D = 1.194 mm/rad,
  #    m_r = (J_m + J_s) / D^2 + M_T = 11.9 kg, ratio 15.2, torque margin 2.1x;
  # 3. winding speed 314 rad/s x D = 0.37 m/s, far above the path's cables;
  # 4. the slider-cable mode at the prototype's 35 rad/s: cables: stiffness.
  lead: 1.1937e-3                  # D [m/rad] = 7.5 mm lead / 2 pi
  motor_inertia: 9.6e-06
  screw_inertia: 6.8e-06
  slider_mass: 0.386
  # C_T [N s/m]: the prototype's damping ratio of the slider-cable mode, 30 / (2 sqrt(5e4 x
  # 40.9)) = 0.0105: 0.0105 x 2 sqrt(1.46e4 x 11.9)
  slider_damping: 8.8
  torque_limit: 1.27
