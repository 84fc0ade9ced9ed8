# sim_bridge: the pybullet robot on the contract topics (crawler_sim_bridge.node, docs/bringup.md).
# The values are the node's defaults; docs/interfaces.md ("Node: sim_bridge") describes each.
sim_bridge:
  ros__parameters:
    # --- bridge loop (crawler_control.bridge_node) ---
    mode: free_run                  # free_run (at real_time_factor) | lockstep (wait for answers)
    publish_rate_hz: 1000.0         # state published once per cycle; each cycle = 1/rate of sim time
    real_time_factor: 1.0           # sim time per wall time when free-running; 0 = as fast as possible
    command_timeout_s: 0.2          # watchdog: a command stream silent this long (sim time) is zeroed
    lockstep_topics: [module_commands]   # streams that must answer each state (+ sea_commands)
    lockstep_timeout_s: 0.5         # wall time before lockstep steps without an answer
    diagnostics_rate_hz: 1.0        # /diagnostics, plus immediately on every level change
    # --- backend ---
    backend: sim                    # sim here; can / can-emulated run through hw_bridge
    scenario: vertical_acrylic      # name in config/scenarios/ or a path to a scenario YAML
    physics_hz: 1000.0              # physics steps per sim second
    gui: false                      # pybullet GUI (needs DISPLAY; headless otherwise)
    mu: -1.0                        # wall friction override; < 0 = the scenario's friction_mu
    sea: "on"                       # J2/J3: SEAs ("on") or passive springs ("off"); springs from config/run.yaml
    snapshot_dir: ""                # where the snapshot service writes PNGs ("" = current directory)
