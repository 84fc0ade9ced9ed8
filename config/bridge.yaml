# bridge: the robot on the contract topics, one node for every backend (crawler_bridge,
# docs/interfaces.md "Node: bridge"). The values are the node's defaults; each backend reads
# its own section. On the robot add the profile bridge_can.yaml.
/**/bridge:
  ros__parameters:
    backend: sim                    # sim (pybullet) | can (the robot's bus) | can-emulated (emulated boards + pybullet)
    # --- bridge loop (crawler_bridge.node) ---
    mode: free_run                  # free_run (at real_time_factor) | lockstep (wait for answers)
    # publish_rate_hz: robot.yaml control_rates.sea_hz (200 Hz, the boards' SEA loop): the state
    # is published once per cycle, each cycle = 1/rate of backend time; not repeated here
    real_time_factor: 1.0           # sim time per wall time when free-running; 0 = as fast as possible
    command_timeout_s: 0.2          # watchdog: a command stream silent this long (backend time) holds its last command
    lockstep_topics: [module_commands]   # streams that must answer each state (+ sea_commands)
    lockstep_timeout_s: 0.5         # wall time before lockstep steps without an answer
    arm_streams: [module_commands, sea_commands]   # the robot holds until each has commanded (sea off: [module_commands])
    wait_for_controllers: true      # simulated backends: time stands still until then (false: it runs, the robot held)
    diagnostics_rate_hz: 1.0        # /diagnostics, plus immediately on every level change
    # --- sim and can-emulated: the pybullet plant ---
    scenario: vertical_acrylic      # name in config/scenarios/ or a path to a scenario YAML
    physics_hz: 1000.0              # physics steps per sim second
    gui: false                      # pybullet GUI (needs DISPLAY; headless otherwise)
    mu: -1.0                        # wall friction override; < 0 = the scenario's friction_mu
    sea: "on"                       # sim: J2/J3 SEAs ("on") or passive springs ("off"); springs from config/run.yaml
    snapshot_dir: ""                # sim: where the snapshot service writes PNGs ("" = current directory)
    # --- can and can-emulated: the bus (docs/can_protocol.md) ---
    interface: socketcan            # any python-can interface (socketcan, pcan, kvaser, virtual, ...)
    channel: can0
    bitrate: 1000000                # bit/s; the DBC schedule is budgeted for 1 Mbit/s
    dbc_file: omnicrawler.dbc       # in share/omnicrawler/config, or a path
    node_ids: [1, 2, 3, 4, 5]       # CAN node ids of boards M1, M2, M3, SEA_J2, SEA_J3
    tx_timeout_s: 0.002             # longest one send may block
    bus_error_threshold: 3          # consecutive send/receive failures taken as bus-off
    reopen_backoff_initial_s: 0.1   # bus-off recovery: first re-open after this, doubling ...
    reopen_backoff_max_s: 2.0       # ... up to this
    log_file: ""                    # .asc or .blf: log every frame (python-can format), "" = off
    # --- can and can-emulated: the boards ---
    rx_timeout_s: 0.05              # a board silent this long is stale: it is sent the hold
    board_heartbeat_timeout_s: 0.3  # sent to the boards: their watchdog on the host heartbeat
    board_setpoint_timeout_s: 0.1   # sent to the boards: their watchdog on each setpoint frame
    auto_enable: true               # enable the boards once all are ready (else: enable service)
    # --- can: torque estimates from encoders (calibration of the real robot) ---
    sea_zero_offset_rad: [0.0, 0.0]     # J2, J3: motor - joint angle at zero spring torque
    spring_preload_nm: [0.0, 0.0]       # J1, J4: spring torque at spring_reference_rad
    spring_reference_rad: [0.0, 0.0]    # J1, J4: joint angle of the preload
