# The CANopen bus of the prototype (config/robot.yaml: n = 3 joints, m = 6 cables): six CiA 402
# servo drives in cyclic synchronous torque mode (CST), one per cable, and one load-cell /
# joint-encoder module.  Read by cdsm_core.fieldbus.canopen_backend.CanopenBackend (the hardware
# node's hardware_config) and by the simulated slaves (cdsm_core.fieldbus.sim_slaves).  For real
# drives: set interface/channel to the adapter (socketcan / can0), each node_id to the drive's,
# the eds to the vendor's file, and the scaling to the drive's units (docs/CANOPEN.md).
# Relative paths are taken from this file's folder.
bus:
  # python-can interface and channel.  `virtual` is python-can's in-process bus: the simulated
  # slaves run beside the backend in their own thread (this VM's kernel has no vcan).  Real
  # drives on a SocketCAN adapter: interface socketcan, channel can0.
  interface: virtual
  channel: cdsm_canopen
  # Classical CAN's highest bitrate: one cycle carries 1 SYNC + 6 RPDOs + 18 TPDOs, 3.07 ms of
  # frames at 1 Mbit/s with worst-case bit stuffing (cdsm_core.fieldbus.bus_config.bus_time),
  # 77 % of the 4 ms cycle.  A lower bitrate cannot carry this robot at 250 Hz (the loader
  # refuses a cycle that does not fit in the period).
  bitrate: 1000000
  # Sync window [s] (the role of CiA 301's 0x1007): how long after its SYNC the master waits
  # for the TPDOs answering it; a TPDO arriving later is late (counted, discarded).  This
  # file drives the simulated slaves on the in-process bus, which answer a SYNC in ~3 ms on
  # an idle core but 10-30 ms on this shared 2-core VM (the plant step plus GIL hand-offs
  # between the slaves' and the master's threads: docs/CANOPEN.md); the simulated world waits
  # for its SYNC, so a long window costs nothing while frames arrive and only delays noticing
  # a lost one.  Real drives: 3.5e-3 (the 18 TPDOs need 2.3 ms at 1 Mbit/s, the sample is
  # taken at the SYNC); the loader refuses a window >= the period on any interface but virtual.
  sync_window: 0.25
  # Consecutive SYNCs a TPDO may miss (lost or late) while the sample reuses that PDO's last
  # values; one more and read raises HardwareError (the supervisor trips to safe).  One 4 ms
  # sample of one node is well inside what the controllers' bounded ages tolerate; two in a
  # row is a bus or node fault.
  missed_sync_limit: 1
  # Heartbeat (0x1017) each slave produces [s], written at configure; and the consumer time
  # [s] after which a silent node is a fault: 5 producer periods, so four lost heartbeats or
  # a heartbeat thread starved for 0.4 s on a loaded host are tolerated.  Heartbeat is the
  # slow net: a node that stops its PDOs is caught first by missed_sync_limit (two SYNCs); a
  # node that keeps its PDOs but leaves operational or stops its heartbeat only by this.
  heartbeat_producer: 0.1
  heartbeat_consumer: 0.5
  # How long configure waits for each SDO answer, boot-up heartbeat and 402 state change [s].
  response_timeout: 1.0

devices:
  # Device types: EDS file and the PDO mapping the master writes at configure (CiA 301:
  # index, sub-index; synchronous transmission type 1, COB-IDs the EDS defaults).
  drive:
    eds: cia402_cst_drive.eds
    rpdo:
      # controlword, target torque [per mille of rated], torque offset (the quick stop hold's
      # static torque): 6 bytes, one frame per drive per cycle.
      1: [[0x6040, 0], [0x6071, 0], [0x60B2, 0]]
    tpdo:
      # statusword, position actual [counts], torque actual [per mille]: exactly 8 bytes
      1: [[0x6041, 0], [0x6064, 0], [0x6077, 0]]
      # velocity actual [counts/s], digital inputs (bit 3 interlock: the e-stop chain)
      2: [[0x606C, 0], [0x60FD, 0]]
  sensor_module:
    eds: loadcell_encoder_module.eds
    rpdo: {}
    tpdo:
      1: [[0x6401, 1], [0x6401, 2], [0x6401, 3], [0x6401, 4]]   # load cells 1-4 [0.1 N]
      2: [[0x6401, 5], [0x6401, 6]]                             # load cells 5-6
      3: [[0x2100, 1], [0x2100, 2]]                             # joint encoders 1-2 [counts]
      4: [[0x2100, 3]]
      5: [[0x2101, 1], [0x2101, 2]]                             # joint velocities [counts/s]
      6: [[0x2101, 3]]

# Which drive winds which cable: motor_i winds cable_i (the hardware interface's motor names).
# Node ids 1-6: the drives' rotary switches; any order works, the sample is matched by name.
drives:
  - {motor: motor_1, cable: cable_1, node_id: 1}
  - {motor: motor_2, cable: cable_2, node_id: 2}
  - {motor: motor_3, cable: cable_3, node_id: 3}
  - {motor: motor_4, cable: cable_4, node_id: 4}
  - {motor: motor_5, cable: cable_5, node_id: 5}
  - {motor: motor_6, cable: cable_6, node_id: 6}

sensor_module:
  node_id: 7
  # 0x6401 sub k reads this cable's load cell (the cables' order in robot.yaml)
  load_cells: [cable_1, cable_2, cable_3, cable_4, cable_5, cable_6]
  # 0x2100 / 0x2101 sub k read this joint's encoder
  joints: [joint_1, joint_2, joint_3]

scaling:
  # Motor encoder: 20-bit absolute (config/plant.yaml sensors.motor_encoder), so 0x6064 counts
  # 2 pi / 2^20 rad each and 0x606C counts/s (the drive's position unit per second).
  motor_counts_per_rev: 1048576
  # Rated torque [N m] that 0x6071 / 0x6077 / 0x60B2 are per mille of: robot.yaml's
  # drive.torque_limit (a 400 W servo's 1.27 N m).  Checked against the drive's 0x6076 (mN m)
  # at configure: a drive with another rated torque would scale every command wrongly.
  # Resolution 1.27 mN m = 2.0 N of cable tension through D = 0.6366 mm/rad.
  rated_torque: 1.27
  # Load cells [N per unit of 0x6401]: the transmitter's 0.1 N display resolution
  # (config/plant.yaml sensors.load_cell); INTEGER16 then spans +-3276 N, above the 2 kN
  # breaking load.
  load_cell_unit: 0.1
  # Joint encoders: 17-bit absolute (config/plant.yaml sensors.joint_encoder); velocity in
  # counts/s, so the module's 4 ms backward difference is an exact integer (250 x counts).
  joint_counts_per_rev: 131072

# The wired e-stop chain as the drives report it: a digital input bit of 0x60FD (CiA 402 bit 3,
# interlock), mapped in TPDO2.  null: only an uncommanded quick stop active is reported.
estop_input: {index: 0x60FD, bit: 3}

# Where the drive takes the quick stop's hold gains (settings hold_stiffness [N m/rad] and
# hold_damping [N m s/rad], written by SDO at configure): the simulated drive's manufacturer
# objects 0x2010 / 0x2011 (REAL32).  A real drive holds with its own position loop: null.
hold_gains: {stiffness: 0x2010, damping: 0x2011}
