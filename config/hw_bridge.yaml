# hw_bridge: the robot's CAN bus on the contract topics (crawler_hw_bridge, docs/can_protocol.md).
# The CAN values below are also the defaults of CanBackend; docs/interfaces.md lists every one.
hw_bridge:
  ros__parameters:
    # --- bridge loop (crawler_control.bridge_node) ---
    publish_rate_hz: 200.0          # bus serviced, joint_states published, once per cycle
    command_timeout_s: 0.2
    # --- bus ---
    backend: can                    # can: the real bus; can-emulated: emulated boards + pybullet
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
    # --- boards ---
    rx_timeout_s: 0.05              # a board silent this long is stale: its actuators get zero
    board_heartbeat_timeout_s: 0.3  # sent to the boards: their watchdog on the host heartbeat
    board_setpoint_timeout_s: 0.1   # sent to the boards: their watchdog on each setpoint frame
    auto_enable: true               # enable the boards once all are ready (else: enable service)
    # --- torque estimates from encoders (calibration of the real robot) ---
    sea_zero_offset_rad: [0.0, 0.0]     # J2, J3: motor - joint angle at zero spring torque
    spring_preload_nm: [0.0, 0.0]       # J1, J4: spring torque at spring_reference_rad
    spring_reference_rad: [0.0, 0.0]    # J1, J4: joint angle of the preload
