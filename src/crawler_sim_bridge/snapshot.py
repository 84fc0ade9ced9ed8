"""Pictures of the simulation: the robot in its pipe rendered to a PNG with pybullet's
TinyRenderer (works headless)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from scipy.spatial.transform import Rotation

from crawler_model.pipes import PipeWorld
from crawler_sim_bridge.world import add_pipe_visuals


def render_snapshot(
    client: Any,
    cid: int,
    robot_id: int,
    world: PipeWorld,
    axis_offset_m: float,
    path: str | Path,
    width: int,
    height: int,
    distance_m: float,
) -> Path:
    """Render robot ``robot_id`` in ``world`` to the PNG ``path`` (``width`` × ``height`` px,
    camera ``distance_m`` m away) and return the path. ``client``: the BulletClient of
    physics client ``cid``.

    The camera looks at the pipe axis (``axis_offset_m`` = (D − d)/2 from ``base_link`` toward
    wall A) across the zig-zag plane, slightly from above, the pipe axis up in the image; the
    wall on the camera side is cut away (temporary visual bodies, removed again).
    """
    import matplotlib.image

    pb = pybullet
    pos, orn = pb.getBasePositionAndOrientation(robot_id, physicsClientId=cid)
    rot = Rotation.from_quat(orn).as_matrix()
    target = np.asarray(pos) + rot[:, 2] * axis_offset_m
    side = rot[:, 1]
    # Slightly from the modules-1/3 side and from above, to show the pipe's curvature.
    eye = target + (side + 0.25 * rot[:, 2] + 0.15 * rot[:, 0]) * distance_m
    visuals = add_pipe_visuals(client, world, cutaway=side)
    try:
        view = pb.computeViewMatrix(eye.tolist(), target.tolist(), rot[:, 0].tolist())
        proj = pb.computeProjectionMatrixFOV(40.0, width / height, 0.05, 5.0)
        _, _, rgba, _, _ = pb.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            lightDirection=(eye + rot[:, 0] * distance_m).tolist(),
            physicsClientId=cid,
        )
    finally:
        for body in visuals:
            pb.removeBody(body, physicsClientId=cid)
    image = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3]
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(out, image)
    return out
