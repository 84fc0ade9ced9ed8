"""The teleop core's test rig: the Xbox-like mapping the tests use, Joy samples and a driver
that feeds them at 20 Hz and records what the node would publish or ask for."""

from dataclasses import replace

from crawler_control.teleop import JoySample, JoyTeleop
from crawler_control.teleop_config import TeleopConfig

# Xbox-like layout: deadman LB=4, turbo RB=5, e-stop B=1, reset Back+Start=6+7, branch release A=0,
# roll snap X=2.
CFG = TeleopConfig(
    enable_button=4,
    enable_turbo_button=5,
    axis_linear_x=1,
    scale_linear_x=0.05,
    scale_linear_turbo_x=0.1,
    axis_angular_roll=3,
    scale_angular_roll=0.3,
    scale_angular_turbo_roll=0.6,
    e_stop_button=1,
    reset_e_stop_buttons=(6, 7),
    joy_timeout_s=0.5,
    branch_release_button=0,
    roll_snap_button=2,
    sea_controller_node="sea_torque_controller",
)
DEADMAN, TURBO, ESTOP, BACK, START, BRANCH, SNAP = 4, 5, 1, 6, 7, 0, 2
#: Only the deadman (button 0) and the crawl axis (0) in use.
MINIMAL = replace(
    CFG,
    enable_button=0,
    enable_turbo_button=-1,
    axis_linear_x=0,
    axis_angular_roll=-1,
    e_stop_button=-1,
    reset_e_stop_buttons=(),
    branch_release_button=-1,
    roll_snap_button=-1,
)


def joy(t, lin=0.0, roll=0.0, pressed=(), n_axes=6, n_buttons=11, stamp=None, value=1):
    axes = [0.0] * n_axes
    if n_axes > 1:
        axes[1] = lin
    if n_axes > 3:
        axes[3] = roll
    buttons = [0] * n_buttons
    for b in pressed:
        buttons[b] = value
    return JoySample(t if stamp is None else stamp, tuple(axes), tuple(buttons))


class Driver:
    """Feeds samples at 20 Hz and records what would be published, asked of the bridge, of
    sea_torque_controller's branch release and of roll_alignment's snap."""

    def __init__(self, cfg=CFG):
        self.core = JoyTeleop(cfg)
        self.t = 0.0
        self.published = []
        self.requests = []
        self.releases = []
        self.snaps = []

    def record(self, out):
        if out.command is not None:
            self.published.append(out.command)
        if out.request is not None:
            self.requests.append(out.request)
        if out.branch_release is not None:
            self.releases.append(out.branch_release)
        if out.roll_snap is not None:
            self.snaps.append(out.roll_snap)
        return out

    def send(self, dt=0.05, **kw):
        self.t += dt
        return self.record(self.core.update(joy(self.t, **kw), self.t))

    def bridge(self, latched):
        """The bridge reports its latch on e_stop_state."""
        return self.record(self.core.bridge_state(latched))
