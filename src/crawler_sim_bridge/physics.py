"""One physics step of the simulated robot, which moves only through forces, torques and
contacts:

1. joint states, chassis velocities and wall contacts (`contacts.wall_contacts`) are read from
   pybullet;
2. each module's crawler (`actuators.CrawlerTrack`: two velocity-looped gearmotors on one chain)
   turns its sprocket commands into an axial track force, capped by μN of its wall contacts and
   by the motors' torque–speed line, applied at the normal-force-weighted centre of the
   contacts (the wall itself has no axial friction: the chassis have anisotropic friction
   [1, 1, 0] in their frame, z along the module axis, so the circumferential friction that rolls
   the modules remains);
3. the roll actuators (`VelocityServo`), the springs J1/J4 (`TorsionSpring`) and the SEAs J2/J3
   (`SeaActuator`: rotor ODE in series with k_s) give joint torques, sent with TORQUE_CONTROL;
4. pybullet steps.

Steps 2–3 are `actuation.Actuation`.
"""

from __future__ import annotations

import pybullet

from crawler_sim_bridge.actuation import Actuation
from crawler_sim_bridge.contacts import WallContacts
from crawler_sim_bridge.world import RobotBody


def step_physics(
    cid: int, body: RobotBody, actuation: Actuation, contacts: WallContacts, mu: float
) -> None:
    """Steps 2–4 on client ``cid`` for ``body``, whose wall ``contacts`` of this step were read
    (step 1 reads its joint states here); ``mu``: the wall's friction coefficient."""
    pb, rid = pybullet, body.body_id
    states = pb.getJointStates(rid, body.joint_ids, physicsClientId=cid)
    q = [s[0] for s in states]
    qd = [s[1] for s in states]
    normal, points, axes = contacts.normal_n, contacts.points_m, contacts.axes
    force, torques = actuation.update(q, qd, contacts, mu)
    for i, f in enumerate(force):
        if f != 0.0 and normal[i] > 0.0:
            ax = axes[i]
            pb.applyExternalForce(
                rid,
                body.chassis_ids[i],
                (f * ax[0], f * ax[1], f * ax[2]),
                points[i],
                pb.WORLD_FRAME,
                physicsClientId=cid,
            )
    pb.setJointMotorControlArray(
        rid,
        body.joint_ids,
        pb.TORQUE_CONTROL,
        forces=torques,
        physicsClientId=cid,
    )
    pb.stepSimulation(physicsClientId=cid)
