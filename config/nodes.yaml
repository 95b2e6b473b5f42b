# Parameters of the five cdsm_ros nodes, in the standard ROS 2 form:
#   <exe> --ros-args --params-file config/nodes.yaml
# GENERATED from cdsm_core/node_parameters.py (python -m cdsm_core.reference_docs --write);
# edit the schema there, not this file.  Every parameter is listed with its default.  Floats
# must be written with a decimal point (ROS parameters are typed: `0.1`, not `1`), and
# out-of-range values are refused at start, naming the parameter, before anything moves.

trajectory_publisher:
  ros__parameters:
    robot_config: ''               # nominal robot model; '' = config/robot.yaml of the package
    experiment_config: ''          # experiment: the path, its timing, the initial offset; '' =
                                   # config/experiment.yaml of the package
    period: 0.004                  # spacing of the trajectory points [s]
    start_delay: 1.0               # experiment time 0 is this long after the graph is ready and the
                                   # trajectory is sent [s]; the high level checks a trajectory
                                   # before it takes it (the paper's 2501 points: ~0.26 s of work in
                                   # 1 ms slices between samples, 0.7 s on a loaded machine); one
                                   # taken late is re-timed to begin then
    # nodes (names) that must be in the graph before the start
    wait_for_nodes: [hardware_node, high_level_controller, low_level_controller]
    min_subscribers: 1             # subscribers joint_trajectory needs before the start; the high
                                   # level; the bring-up asks 2, with the recorder
    # topics a node named "recorder" must have subscribed before the start, so the bag holds the
    # whole run; [''] = none; the bring-up lists them
    wait_for_recorded_topics: ['']
    # node:topic pairs: the node must have accepted samples on the topic (its /diagnostics) before
    # the start; [''] = none; a node in the graph is not yet a matched reader: the high level once
    # got its first sample 0.98 s after the start
    wait_for_inputs: ['high_level_controller:joint_states', 'low_level_controller:cable_tensions']
    ready_timeout: 120.0           # give up (exit code 3) if the graph is not ready in this time
                                   # [s]
    realtime_priority: 0           # SCHED_FIFO priority of every thread of this node (1-98; 0 =
                                   # normal scheduler); not in the 4 ms cycle: the normal scheduler
                                   # is right
    cpu_affinity: ''               # CPUs this node's threads may run on, e.g. '1' or '0-1'; '' =
                                   # any
    diagnostics_period: 1.0        # /diagnostics period [s]

high_level_controller:
  ros__parameters:
    law: theorem1                  # high-level law: a name of cdsm_core/control/registry.py (HIGH)
    robot_config: ''               # nominal robot model; '' = config/robot.yaml of the package
    controller_config: ''          # gains of every law and the tension distribution; '' =
                                   # config/controllers.yaml of the package
    period: 0.004                  # nominal sample period, for the statistics only (the law uses
                                   # the measured dt) [s]
    frame_id: base                 # frame of end_effector_reference
    observer_delay: 0.0015         # ~/state, joint_reference and end_effector_reference go out this
                                   # long after the set-point [s]; off the cycle the low level and
                                   # the hardware are finishing
    # the node whose publisher alone is taken on joint_states and hardware_node/state (others are
    # refused and named on /diagnostics; cdsm_core/runtime/source_guard.py)
    hardware_source: hardware_node
    acceptance_slice: 0.001        # a new trajectory is checked (joint limits, tensions;
                                   # cdsm_core/control/trajectory_acceptance.py) in slices of at
                                   # most this much work between samples before it is taken [s]; a
                                   # quarter of the 4 ms period, after the sample's own work
    # the nodes whose publishers alone are taken on joint_trajectory (a publisher of any other node
    # listed: every trajectory refused, the held one goes on; cdsm_core/runtime/source_guard.py);
    # add the node of your own planner
    trajectory_source: [trajectory_publisher]
    resume: reenter                # after a hold, once the drives apply again: reenter = hold the
                                   # measured pose and re-enter the trajectory along a re-entry
                                   # segment; hold = hold that pose until a new trajectory arrives;
                                   # the run goes on from where the arm is, never toward a target
                                   # that moved on
    reentry_velocity: 0.25         # peak joint speed of a re-entry segment (or the trajectory's own
                                   # at the joint where faster) [rad/s]; the paper's path peaks at
                                   # 0.23 rad/s (joint 1): a re-entry is no faster than the motion
                                   # itself
    reentry_acceleration: 0.5      # peak joint acceleration of a re-entry segment (or the
                                   # trajectory's own where larger) [rad/s^2]; twice the path's 0.23
                                   # rad/s^2 peak: a 0.15 rad re-entry takes ~1.3 s
    realtime_priority: 0           # SCHED_FIFO priority of every thread of this node (1-98; 0 =
                                   # normal scheduler). Needs root or CAP_SYS_NICE; falls back with
                                   # a warning; cdsm run sets them for the nodes in the 4 ms cycle
    cpu_affinity: ''               # CPUs this node's threads may run on, e.g. '1' or '0-1'; '' =
                                   # any
    diagnostics_period: 1.0        # /diagnostics period [s]
    autostart: true                # configure and activate at start; false: wait for the lifecycle
                                   # transitions (~/change_state); ros2 run of the nodes one by one
                                   # runs the arm; the bring-up sets false and drives the
                                   # transitions itself
    max_stamp_ahead: 0.02          # a sample (or command, or set-point) stamped further ahead of
                                   # this node's clock is refused and never becomes the reference
                                   # for the order of later ones [s]; samples are stamped with their
                                   # tick time before they are sent, so on one machine none is
                                   # ahead; 20 ms (5 samples) bounds what one message stamped just
                                   # inside it can refuse, well under the 100 ms watchdog

low_level_controller:
  ros__parameters:
    law: theorem3                  # low-level law: a name of cdsm_core/control/registry.py (LOW)
    robot_config: ''               # nominal robot model; '' = config/robot.yaml of the package
    controller_config: ''          # controller gains (the law's section); '' =
                                   # config/controllers.yaml of the package
    period: 0.004                  # nominal sample period, for the statistics only [s]
    setpoint_wait: 0.002           # how long a sample waits for the set-point carrying its stamp
                                   # before the newest one is used [s]
    setpoint_max_age: 0.05         # a set-point (or joint/motor state) older than this, relative to
                                   # the sample, is not extrapolated: no command, and the hardware's
                                   # watchdog acts [s]
    setpoint_slew_rate: 1000.0     # after a hold, the set-point is slewed from the measured
                                   # tensions toward the high level's at most this fast per cable
                                   # (cdsm_core.control.low_level.DriveHoldBridge) [N/s]; a ramp
                                   # over one period (0.18 s) of the 5.6 Hz slider-cable mode for a
                                   # 180 N difference: the mode barely rings
    # the node whose publisher alone is taken on cable_tensions, joint_states, motor_states and
    # hardware_node/state (others are refused and named on /diagnostics;
    # cdsm_core/runtime/source_guard.py)
    hardware_source: hardware_node
    # the node whose publisher alone is taken on tension_setpoint (others are refused and named on
    # /diagnostics; cdsm_core/runtime/source_guard.py)
    setpoint_source: high_level_controller
    realtime_priority: 0           # SCHED_FIFO priority of every thread of this node (1-98; 0 =
                                   # normal scheduler). Needs root or CAP_SYS_NICE; falls back with
                                   # a warning; cdsm run sets them for the nodes in the 4 ms cycle
    cpu_affinity: ''               # CPUs this node's threads may run on, e.g. '1' or '0-1'; '' =
                                   # any
    diagnostics_period: 1.0        # /diagnostics period [s]
    autostart: true                # configure and activate at start; false: wait for the lifecycle
                                   # transitions (~/change_state); ros2 run of the nodes one by one
                                   # runs the arm; the bring-up sets false and drives the
                                   # transitions itself
    max_stamp_ahead: 0.02          # a sample (or command, or set-point) stamped further ahead of
                                   # this node's clock is refused and never becomes the reference
                                   # for the order of later ones [s]; samples are stamped with their
                                   # tick time before they are sent, so on one machine none is
                                   # ahead; 20 ms (5 samples) bounds what one message stamped just
                                   # inside it can refuse, well under the 100 ms watchdog

hardware_node:
  ros__parameters:
    # the drives: a class implementing cdsm_core.runtime.hardware_interface.HardwareInterface, as
    # package.module:ClassName; the simulated plant
    hardware_backend: 'cdsm_core.sim.plant_backend:PlantBackend'
    hardware_config: ''            # the backend's own settings (YAML file; '' = none), handed to
                                   # its configure(); the plant backend: plant_config, or a
                                   # realisation of the uncertainty set (uncertainty_config,
                                   # realisation, held_out: cdsm_core/sim/plant_backend.py)
    robot_config: ''               # nominal robot model: names, drive constants and limits; '' =
                                   # config/robot.yaml of the package
    plant_config: ''               # the simulated plant (the truth), for the plant backend; '' =
                                   # config/plant.yaml of the package
    experiment_config: ''          # experiment: q(0) = q_d(0) + initial_offset; '' =
                                   # config/experiment.yaml of the package
    period: 0.004                  # sample period [s]; the paper's 4 ms
    # the node whose publisher alone may command the drives on motor_command (the command-path
    # guard, cdsm_ros/command_guard.py)
    command_source: low_level_controller
    seed: -1                       # sensor-noise seed of the plant backend; -1 takes plant.seed of
                                   # plant_config
    watchdog_timeout: 0.1          # no fresh motor command for this long after the first one ->
                                   # safe state (quick stop and hold) [s]; like fieldbus drives: a
                                   # short VM stall must not trip it
    stale_timeout: 0.02            # a motor command for a sample older than this at a tick is
                                   # stale: hold the tension of that tick until a fresh one arrives,
                                   # instead of applying it open-loop [s]; above normal jitter (four
                                   # late commands), below a stall
    stale_damping: 0.00035         # stale-command tension hold: damping of motor-speed changes [N m
                                   # s/rad]; c = d/D^2 = 860 N s/m, damping ratio ~0.3 of the 5.6 Hz
                                   # slider-cable mode (2 sqrt(k m_r) = 2860 N s/m); the headless
                                   # stall tests measured 0 to 1e-3 alike
    torque_limit: 0.0              # motor torque limit; 0 = the drive's rated torque (robot_config
                                   # drive.torque_limit) [N m]
    tension_limit: 0.0             # cable tension limit: a measured tension above it -> safe state;
                                   # torques clipped to D x limit; 0 = 1.25 x
                                   # cables.tension_bounds.max [N]; 1.25 x 800 N = 1000 N on the
                                   # prototype
    hold_stiffness: 0.05           # quick-stop hold: motor angle stiffness [N m/rad]
    hold_damping: 0.005            # quick-stop hold: motor damping [N m s/rad]; B dt / J_rotor =
                                   # 1.2 < 2: a stable explicit step
    slack_floor: 5.0               # a measured tension below this is a slack cable [N]; a quarter
                                   # of the prototype's 20 N tension_bounds.min, which keeps every
                                   # cable taut over the load cells' noise: a cable this low no
                                   # longer holds the joints it pulls
    slack_time: 0.04               # a cable below slack_floor for this long while running is a
                                   # slack-cable fault [s]; ten samples: not one noisy sample, well
                                   # inside a quarter of the 5.6 Hz slider-cable period that a slack
                                   # cable needs to snap taut again
    slack_reaction: warn           # what a slack-cable fault does: quick_stop = the safe state
                                   # (quick stop and hold, latched until reset); warn = counted and
                                   # logged only; warn until measured on a quiet machine: quick_stop
                                   # tripped graph runs on a loaded VM in the initial transient
                                   # (cable_4 at 0.4 N for 40 ms while stale commands were held); no
                                   # "hold the tensions" reaction is offered: it would hold the
                                   # slack cable slack
    realtime_priority: 0           # SCHED_FIFO priority of every thread of this node (1-98; 0 =
                                   # normal scheduler). Needs root or CAP_SYS_NICE; falls back with
                                   # a warning; cdsm run sets them for the nodes in the 4 ms cycle
    cpu_affinity: ''               # CPUs this node's threads may run on, e.g. '1' or '0-1'; '' =
                                   # any
    diagnostics_period: 1.0        # /diagnostics period [s]
    autostart: true                # configure and activate at start; false: wait for the lifecycle
                                   # transitions (~/change_state); ros2 run of the nodes one by one
                                   # runs the arm; the bring-up sets false and drives the
                                   # transitions itself
    max_stamp_ahead: 0.02          # a sample (or command, or set-point) stamped further ahead of
                                   # this node's clock is refused and never becomes the reference
                                   # for the order of later ones [s]; samples are stamped with their
                                   # tick time before they are sent, so on one machine none is
                                   # ahead; 20 ms (5 samples) bounds what one message stamped just
                                   # inside it can refuse, well under the 100 ms watchdog

robot_state_node:
  ros__parameters:
    robot_config: ''               # nominal robot model: the kinematics of end_effector and the
                                   # markers; '' = config/robot.yaml of the package
    frame_id: base                 # frame of end_effector and robot_markers
    marker_rate: 10.0              # robot_markers rate; 0 = off [Hz]; ~0.3 ms a build: 10 Hz is <
                                   # 0.5 % of a core
    period: 0.004                  # nominal joint_states period, for the statistics only [s]
    take_period: 0.02              # seconds between takes of the samples queued meanwhile (each
                                   # still gets its end_effector); 0 = wake for each sample [s]; a
                                   # wake-up per sample runs on cold caches, several times slower
                                   # than the same work done warm (docs/ARCHITECTURE.md, "Wake-
                                   # ups"); end_effector is not in the cycle
    realtime_priority: 0           # SCHED_FIFO priority of every thread of this node (1-98; 0 =
                                   # normal scheduler); not in the 4 ms cycle (nothing waits for its
                                   # topics)
    cpu_affinity: ''               # CPUs this node's threads may run on, e.g. '1' or '0-1'; '' =
                                   # any
    diagnostics_period: 1.0        # /diagnostics period [s]
