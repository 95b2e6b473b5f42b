# The experiment of section 6.2: path, timing and initial error.
trajectory:
  # Section 6.2.1 gives R, psi, phi0 and phi1; the rest is chosen here.
  radius: 1.012                    # R [m]
  central_angle: 0.5393            # psi [rad]
  phi0: -0.6109                    # plug angle at P0 [rad]
  phi1: 0.5271                     # plug angle at P1 and along the line (the port's axis) [rad]
  # P2 (plugging position) in the x-z plane: 0.43 m out, 0.53 m below joint 1, so the wrist
  # stays 0.60-0.75 m from joint 1 (reach 0.80 m) and |q2| >= 1 rad: far from the stretched-out
  # singularity.  The arc turns counter-clockwise into the line; its centre follows from P1.
  plug_position: [0.43, -0.53]
  line_length: 0.10                # |P1 P2|: a 10 cm plugging stroke (assumed)
  arc_duration: 5.0                # the arc-to-line switch at 5 s, as in the paper's figures
  line_duration: 4.0               # slow plugging stroke (assumed)
  line_accel_fraction: 0.25        # trapezoid: 1 s accelerating, 2 s cruising, 1 s braking
  hold_duration: 1.0               # hold at P2 to finish a 10 s run
  initial_offset: 0.15             # q(0) = q_d(0) + 0.15 rad on every joint (section 6.2.2)
  ik_seed: [0.5, -1.0, -1.0]       # elbow branch: link 1 swings out, joints 2-3 fold back
