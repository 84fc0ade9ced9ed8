"""The pybullet world of a simulation: physics settings, the pipe's wall bodies and the robot's
body placed at the scenario's start (everything that creates or configures pybullet bodies);
`build_world` does it all."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from scipy.spatial.transform import Rotation

from crawler_model.pipes import PipeWorld, perpendicular, plan_world, unit
from crawler_model.scenario import Scenario
from crawler_msgs_py.names import PASSIVE_JOINTS, ROLL_JOINTS
from crawler_sim_bridge.model import SimModel, SimSettings

# Two windings of the 6 quads of a piece (vertex index = 4·station + 2·angle + outer).
_QUADS = ((0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6))
_TRIANGLES = [i for q in _QUADS for i in (q[0], q[1], q[2], q[0], q[2], q[3])]
_TRIANGLES += [i for q in _QUADS for i in (q[2], q[1], q[0], q[3], q[2], q[0])]


def configure_physics(cid: int, model: SimModel, dt_s: float) -> None:
    """Gravity (world −z), the fixed time step ``dt_s`` (s) and the solver settings of
    ``model.sim`` on client ``cid``."""
    sim = model.sim
    pybullet.setGravity(0.0, 0.0, -model.robot.gravity_mps2, physicsClientId=cid)
    pybullet.setPhysicsEngineParameter(
        fixedTimeStep=dt_s,
        numSolverIterations=sim.solver_iterations,
        contactERP=sim.contact_erp,
        contactBreakingThreshold=sim.contact_breaking_threshold_m,
        # Box friction: with pybullet's default cone friction the axial direction, zeroed by
        # the anisotropic friction, takes the whole μN and leaves no circumferential friction.
        enableConeFriction=0,
        numSubSteps=0,
        physicsClientId=cid,
    )


def build_pipe(client: Any, world: PipeWorld, friction: float) -> list[int]:
    """Create one static collision body per piece (no visual shape: pybullet steps about twice
    as fast without them, see `add_pipe_visuals`); returns the body ids (also in ``world``).

    Raises:
        RuntimeError: pybullet refused a shape or a body.
    """
    p = client
    ids = []
    for piece in world.pieces:
        center = piece.vertices.mean(axis=0)
        col = p.createCollisionShape(p.GEOM_MESH, vertices=(piece.vertices - center).tolist())
        if col < 0:
            raise RuntimeError("pybullet refused a pipe wall piece")
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=col,
            basePosition=center.tolist(),
            useMaximalCoordinates=True,
        )
        if body < 0:
            raise RuntimeError("pybullet refused a pipe wall body")
        p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0)
        ids.append(body)
    if len(ids) != len(world.pieces):
        raise RuntimeError(f"built {len(ids)} pipe bodies for {len(world.pieces)} pieces")
    world.body_ids = ids
    return ids


def add_pipe_visuals(
    client: Any,
    world: PipeWorld,
    cutaway: Sequence[float] | None = None,
    rgba: Sequence[float] = (0.62, 0.72, 0.80, 1.0),
) -> list[int]:
    """Visual-only bodies for the wall pieces (for rendering); remove them when done.

    ``cutaway``: a world direction (toward the camera); pieces facing it are left out so the
    camera sees into the pipe.

    Raises:
        ValueError: ``cutaway`` is not a non-zero 3-vector.
    """
    p = client
    view = None if cutaway is None else unit(cutaway, "cutaway")
    ids = []
    for piece in world.pieces:
        if view is not None and piece.outward @ view > 0.2:
            continue
        center = piece.vertices.mean(axis=0)
        vis = p.createVisualShape(
            p.GEOM_MESH,
            vertices=(piece.vertices - center).tolist(),
            indices=_TRIANGLES,
            rgbaColor=list(rgba),
        )
        ids.append(p.createMultiBody(0.0, -1, vis, center.tolist(), useMaximalCoordinates=True))
    return ids


def start_pose(
    scenario: Scenario, diameter_m: float, module_diameter_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The robot's ``base_link`` at the scenario's start: its frame (3×3, columns x, y, z in
    world) and position (m).

    x runs along the pipe (forward), z toward wall A (modules 1 and 3; turned by the scenario's
    roll from the pipe's roll-zero reference), y = z × x; the position puts the module axes
    (D − d)/2 off the pipe axis.
    """
    centre, tangent, _, _ = scenario.main.frame_at(scenario.start_s_m)
    ref = perpendicular(tangent)
    roll = math.radians(scenario.roll_deg)
    wall_a = ref * math.cos(roll) + np.cross(tangent, ref) * math.sin(roll)
    frame = np.column_stack([tangent, np.cross(wall_a, tangent), wall_a])
    offset = (diameter_m - module_diameter_m) / 2.0
    return frame, centre - wall_a * offset


@dataclass(frozen=True, eq=False)
class RobotBody:
    """The robot's pybullet body and the indices of what the simulation drives."""

    body_id: int
    passive_ids: list[int]  # joints J1..J4
    roll_ids: list[int]  # roll joints m1..m3
    #: chassis link of each module (the child link of its roll joint)
    chassis_ids: list[int] = field(init=False)
    #: the joints under TORQUE_CONTROL: J1..J4, then the roll joints
    joint_ids: list[int] = field(init=False)
    #: chassis link -> module index
    chassis_of: dict[int, int] = field(init=False)

    def __post_init__(self) -> None:
        chassis = list(self.roll_ids)
        object.__setattr__(self, "chassis_ids", chassis)
        object.__setattr__(self, "joint_ids", self.passive_ids + self.roll_ids)
        object.__setattr__(self, "chassis_of", {link: i for i, link in enumerate(chassis)})


def load_robot(
    cid: int,
    urdf: str,
    position: np.ndarray,
    frame: np.ndarray,
    joint_angles_rad: Sequence[float],
    mu: float,
    sim: SimSettings,
) -> RobotBody:
    """Load the ``urdf`` text at ``position`` (m) / ``frame`` (see `start_pose`), set J1..J4 to
    ``joint_angles_rad``, turn the default joint motors off and give the chassis the wall
    contact: friction ``mu`` against the pipe (none axial: the tracks give it), stiffness and
    damping from ``sim``."""
    pb = pybullet
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "omnicrawler.urdf"
        path.write_text(urdf, encoding="utf-8")
        rid = pb.loadURDF(
            str(path),
            position.tolist(),
            Rotation.from_matrix(frame).as_quat().tolist(),
            flags=pb.URDF_USE_IMPLICIT_CYLINDER,
            physicsClientId=cid,
        )
    index = {}
    for j in range(pb.getNumJoints(rid, physicsClientId=cid)):
        index[pb.getJointInfo(rid, j, physicsClientId=cid)[1].decode()] = j
    body = RobotBody(rid, [index[n] for n in PASSIVE_JOINTS], [index[n] for n in ROLL_JOINTS])
    for j, q in zip(body.passive_ids, joint_angles_rad, strict=True):
        pb.resetJointState(rid, j, float(q), 0.0, physicsClientId=cid)
    # Default joint motors off, else they fight the TORQUE_CONTROL torques.
    pb.setJointMotorControlArray(
        rid,
        body.joint_ids,
        pb.VELOCITY_CONTROL,
        forces=[0.0] * len(body.joint_ids),
        physicsClientId=cid,
    )
    for link in range(-1, pb.getNumJoints(rid, physicsClientId=cid)):
        pb.changeDynamics(rid, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
    for link in body.chassis_ids:
        pb.changeDynamics(
            rid,
            link,
            lateralFriction=mu / sim.pipe_friction,
            anisotropicFriction=[1.0, 1.0, 0.0],  # no axial friction: the track gives it
            rollingFriction=0.0,
            spinningFriction=0.0,
            restitution=0.0,
            contactStiffness=sim.contact_stiffness_npm,
            contactDamping=sim.contact_damping_nspm,
            physicsClientId=cid,
        )
    return body


def build_world(
    client: Any,
    model: SimModel,
    scenario: Scenario,
    diameter_m: float,
    dt_s: float,
    urdf: str,
    joint_angles_rad: np.ndarray,
    mu: float,
) -> tuple[PipeWorld, RobotBody]:
    """On BulletClient ``client``: the physics settings (`configure_physics`), the pipe world of
    ``scenario`` planned and built, and the robot (`load_robot`: ``urdf``, J1..J4 at
    ``joint_angles_rad``, friction ``mu``) at its start (`start_pose`) in the pipe of diameter
    ``diameter_m`` (m). Returns the world and the robot's body."""
    cid, sim = client._client, model.sim
    configure_physics(cid, model, dt_s)
    world = plan_world(
        scenario.paths, sim.pipe_facets, sim.pipe_wall_thickness_m, sim.bend_segment_deg
    )
    frame, position = start_pose(scenario, diameter_m, model.robot.module_diameter_m)
    build_pipe(client, world, sim.pipe_friction)
    return world, load_robot(cid, urdf, position, frame, joint_angles_rad, mu, sim)
