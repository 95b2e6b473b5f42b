# Parameters of the five cdsm_ros nodes, in the standard ROS 2 form:
#   <exe> --ros-args --params-file config/nodes.yaml
# Every parameter is listed with its default.  Floats must be written with a decimal point
# (ROS parameters are typed: `0.1`, not `1`), and out-of-range values are refused at start,
# naming the parameter, before anything moves.  Config-file paths: '' means
# share/cdsm_ros/config/<file> of the installed package (else the source tree's config/).
trajectory_publisher:
  ros__parameters:
    robot_config: ''
    experiment_config: ''          # experiment.yaml: the path, its timing, the initial offset
    period: 0.004                  # spacing of the trajectory points [s]
    start_delay: 0.5               # experiment time 0 is 0.5 s after the trajectory is sent [s]
    wait_for_nodes: [hardware_node, high_level_controller, low_level_controller]
    min_subscribers: 1             # joint_trajectory subscribers: the high level (bring-up: 2, + the recorder)
    wait_for_recorded_topics: ['']  # topics the recorder must be on before the start ('' = none; bring-up lists them)
    wait_for_inputs: ['high_level_controller:joint_states', 'low_level_controller:cable_tensions']  # samples these nodes must have accepted (their /diagnostics) before the start: a node in the graph is not yet a matched reader
    ready_timeout: 120.0           # [s]; exit code 3 if the graph is not ready by then
    diagnostics_period: 1.0
    realtime_priority: 0           # not in the 4 ms cycle: the normal scheduler is right
    cpu_affinity: ''               # e.g. '1'; '' = any CPU

high_level_controller:
  ros__parameters:
    law: theorem1                  # theorem1 | theorem2 | pid
    robot_config: ''
    controller_config: ''          # controllers.yaml (gains of every law + tension distribution)
    period: 0.004                  # nominal period, for the statistics only [s]
    frame_id: base                 # frame of end_effector_reference
    observer_delay: 0.0015         # [s] ~/state, joint_reference, end_effector_reference go out this long after
                                   # the set-point: off the cycle the low level and the hardware are finishing
    diagnostics_period: 1.0
    realtime_priority: 0           # SCHED_FIFO priority, 0 = normal scheduler (cdsm run sets them)
    cpu_affinity: ''               # e.g. '1'; '' = any CPU

low_level_controller:
  ros__parameters:
    robot_config: ''
    controller_config: ''          # controllers.yaml, section low_level (Theorem 3)
    period: 0.004
    setpoint_wait: 0.002           # wait up to 2 ms for the set-point carrying a sample's stamp [s]
    setpoint_max_age: 0.05         # [s] never extrapolate a set-point (or use joint/motor states) older than this:
                                   # no command then, and the hardware's watchdog acts
    diagnostics_period: 1.0
    realtime_priority: 0           # SCHED_FIFO priority, 0 = normal scheduler (cdsm run sets them)
    cpu_affinity: ''               # e.g. '1'; '' = any CPU

hardware_node:
  ros__parameters:
    hardware_backend: cdsm_core.sim.plant_backend:PlantBackend  # the drives (package.module:Class implementing
                                   # cdsm_core.runtime.hardware_interface.HardwareInterface); default: the simulated plant
    hardware_config: ''            # the backend's own settings file, handed to its configure ('' = none; the plant uses plant_config)
    robot_config: ''               # nominal model: names, drive constants and limits
    plant_config: ''               # plant.yaml: the simulated truth, sensors, integration (plant backend)
    experiment_config: ''          # q(0) = q_d(0) + initial_offset
    period: 0.004                  # sample period [s] (the paper's 4 ms)
    seed: -1                       # sensor-noise seed of the plant backend; -1 = plant.seed of plant_config
    watchdog_timeout: 0.1          # [s], like fieldbus drives: a short VM stall must not trip it
    stale_timeout: 0.02            # [s] command older than this at a tick: tension hold until a fresh one
    stale_damping: 3.5e-4          # [N m s/rad] tension hold's damping of motor-speed changes: c = d/D^2 =
                                   # 860 N s/m, damping ratio ~0.3 of the 5.6 Hz slider-cable mode
                                   # (2 sqrt(k m_r) = 2860 N s/m); the headless stall tests measured 0 to 1e-3 alike
    torque_limit: 0.0              # [N m]; 0 = the drive's rated torque (robot.yaml)
    tension_limit: 0.0             # [N]; 0 = 1.25 x tension_bounds.max = 1000 N
    hold_stiffness: 0.05           # quick-stop hold: motor angle stiffness [N m/rad]
    hold_damping: 0.005            # quick-stop hold: motor damping [N m s/rad] (B dt / J_rotor = 1.2 < 2)
    diagnostics_period: 1.0
    realtime_priority: 0           # SCHED_FIFO priority, 0 = normal scheduler (cdsm run sets them)
    cpu_affinity: ''               # e.g. '1'; '' = any CPU

robot_state_node:
  ros__parameters:
    robot_config: ''               # nominal model: the kinematics of end_effector and the markers
    frame_id: base                 # frame of end_effector and robot_markers
    marker_rate: 10.0              # robot_markers [Hz]; 0 = off (~0.3 ms a build: 10 Hz < 0.5 % of a core)
    period: 0.004                  # nominal joint_states period, for the statistics only [s]
    diagnostics_period: 1.0
    realtime_priority: 0           # not in the 4 ms cycle (nothing waits for its topics): the normal scheduler
    cpu_affinity: ''               # e.g. '1'; '' = any CPU
