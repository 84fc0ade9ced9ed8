"""Which DBC signal carries which contract joint: the robot's wiring, shared by the host driver
and the firmware emulator so the two cannot disagree. Pure data; units are those of the DBC.

Module ``m<i>`` has board ``M<i>`` (drive left/right, roll; M1 and M3 also read the J1/J4
spring-joint encoders, M2 carries the IMU, as ``base_link`` lies on module 2's axis); SEA joint
``j2``/``j3`` has board ``SEA_J2``/``SEA_J3`` (motor at the gearbox output + joint encoder).
"""

from __future__ import annotations

from dataclasses import dataclass

from crawler_model.config import RobotSpec, load_robot_file
from crawler_msgs_py.names import MODULES, SEA_JOINTS


@dataclass(frozen=True)
class Sig:
    kind: str
    signal: str


@dataclass(frozen=True)
class JointWiring:
    """One contract joint on one board.

    ``current`` is the motor current (A); the joint's effort is ``torque_constant`` (the robot.yaml
    actuator group: drive, roll or sea) × current. Joints without a current get their effort
    from the spring model (see :class:`crawler_hw_bridge.backend.CanBackend`).
    """

    joint: str
    board: str
    position: Sig
    velocity: Sig
    current: Sig | None = None
    actuator: str | None = None  # "drive" | "roll" | "sea"
    command_velocity: Sig | None = None
    command_effort: Sig | None = None


def module_board(module: str) -> str:
    return "M" + module.removeprefix("m")


def sea_board(joint: str) -> str:
    return "SEA_" + joint.upper()


IMU_BOARD = module_board(MODULES[1])
#: ImuState field -> (kind, signals in order)
IMU_SIGNALS: dict[str, tuple[str, tuple[str, ...]]] = {
    "orientation": ("ImuQuat", ("X", "Y", "Z", "W")),
    "angular_velocity": ("ImuGyro", ("X", "Y", "Z")),
    "linear_acceleration": ("ImuAccel", ("X", "Y", "Z")),
}
#: Spring-joint encoders read by the end-module boards.
SPRING_JOINT_BOARDS: dict[str, str] = {
    "j1": module_board(MODULES[0]),
    "j4": module_board(MODULES[-1]),
}


def _wiring() -> tuple[JointWiring, ...]:
    rows: list[JointWiring] = []
    for module in MODULES:
        board = module_board(module)
        for side in ("Left", "Right"):
            rows.append(
                JointWiring(
                    f"{module}_drive_{side.lower()}",
                    board,
                    position=Sig("DriveEncoder", f"Pos{side}"),
                    velocity=Sig("DriveVelCurrent", f"Vel{side}"),
                    current=Sig("DriveVelCurrent", f"Current{side}"),
                    actuator="drive",
                    command_velocity=Sig("DriveCmd", f"Vel{side}"),
                    command_effort=Sig("DriveCmd", f"TorqueFf{side}"),
                )
            )
        rows.append(
            JointWiring(
                f"{module}_roll",
                board,
                position=Sig("RollFeedback", "Pos"),
                velocity=Sig("RollFeedback", "Vel"),
                current=Sig("RollFeedback", "Current"),
                actuator="roll",
                command_velocity=Sig("RollCmd", "Vel"),
                command_effort=Sig("RollCmd", "TorqueFf"),
            )
        )
    for joint, board in SPRING_JOINT_BOARDS.items():
        rows.append(
            JointWiring(joint, board, Sig("JointEncoder", "Pos"), Sig("JointEncoder", "Vel"))
        )
    for joint in SEA_JOINTS:
        board = sea_board(joint)
        rows.append(
            JointWiring(joint, board, Sig("JointEncoder", "Pos"), Sig("JointEncoder", "Vel"))
        )
        rows.append(
            JointWiring(
                f"{joint}_sea_motor",
                board,
                position=Sig("SeaMotorFeedback", "Pos"),
                velocity=Sig("SeaMotorFeedback", "Vel"),
                current=Sig("SeaMotorFeedback", "Current"),
                actuator="sea",
                command_effort=Sig("SeaCmd", "Torque"),
            )
        )
    return tuple(rows)


WIRING: tuple[JointWiring, ...] = _wiring()
BOARDS: tuple[str, ...] = tuple(dict.fromkeys(w.board for w in WIRING))


ACTUATOR_GROUPS: tuple[str, ...] = ("drive", "roll", "sea")


def torque_constants(robot: RobotSpec | None = None) -> dict[str, float]:
    """``torque_constant_nm_per_a`` of each actuator group (Nm/A at the output) of ``robot``
    (default: the ``robot`` section of the installed robot.yaml, see
    `crawler_model.config.load_robot_file`, which checks that each is > 0).

    Raises:
        ValueError: the default robot.yaml is invalid.
    """
    spec = load_robot_file().robot if robot is None else robot
    return {group: getattr(spec, group).torque_constant_nm_per_a for group in ACTUATOR_GROUPS}


def command_signals(board: str) -> dict[str, list[tuple[str, str, str]]]:
    """Command frames of ``board``: kind -> [(signal, joint, 'velocity' | 'effort')]."""
    frames: dict[str, list[tuple[str, str, str]]] = {}
    for w in WIRING:
        if w.board != board:
            continue
        for attr, sig in (("velocity", w.command_velocity), ("effort", w.command_effort)):
            if sig is not None:
                frames.setdefault(sig.kind, []).append((sig.signal, w.joint, attr))
    return frames
