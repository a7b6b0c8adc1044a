"""The juggle's replay: the whole juggle in one Meshcat scene, framed as the throw's is.

``frame_juggle`` sets the camera so that the paddle and the ball's highest point (its highest
apex, or the drop) are in view, whitens the background with the throw's lights
(``diagrams.replay``), draws the ball's path as a thin trail and the desired apex as a red
line above the paddle. ``juggle_table`` is the overlay: the juggle's result (consecutive hits,
why it ended) and a row per hit (n, the command, the apex error, where the ball came down,
the status), each row carrying its values in data-* attributes, exactly as the JSON has them.

The ball's path is ``JuggleTask.ball_path()``: a logger the Meshcat brings, at the camera's
instants, so the juggle's numbers are those of the juggle without.
"""

from __future__ import annotations

import html
import json
import math

import numpy as np
from pydrake.geometry import Box, Meshcat, Rgba
from pydrake.math import RigidTransform

from diagrams.replay_page import ASPECT, FOV_DEG, ROOT, TARGET_RGBA, cm_text, style_scene

TRAIL_RGBA = Rgba(0.95, 0.45, 0.0, 0.45)  # the ball's path: orange as the throw's, faint (a long juggle)
APEX_LINE = (0.40, 0.004, 0.006)  # the desired apex's red line (x, y, z sizes) [m]
MOUNT_BELOW = 0.15  # the framing shows this much of the mount below the paddle's surface [m]
MARGIN = 0.08  # [m] around the paddle and the highest apex
# The scene is framed in the right of the page (the overlay holds the bottom left): the box's
# centre at this fraction of the width from the left, its width within SCENE_WIDTH of the page's.
SCENE_CENTRE, SCENE_WIDTH = 0.72, 0.5


def frame_juggle(meshcat: Meshcat, *, surface_home: float, half_width: float, z_plane: float,
                 apex_height: float, path=None) -> dict:
    """The camera on the paddle and the ball's highest point; the trail and the desired apex.
    Returns the box framed (x_lo, x_hi, z_lo, z_hi [m]) and the highest point's height."""
    style_scene(meshcat)
    target = z_plane + apex_height
    highest = target
    x_lo, x_hi = -half_width - MARGIN, half_width + MARGIN
    if path is not None and np.asarray(path).shape[1]:
        path = np.asarray(path, dtype=float)
        highest = float(np.max(path[2]))
        # The ball's x while it is near the paddle (where it is seen against it).
        x_lo, x_hi = min(x_lo, float(np.min(path[0])) - MARGIN), max(x_hi, float(np.max(path[0])) + MARGIN)
        x_lo, x_hi = max(x_lo, -1.0), min(x_hi, 1.0)
    z_lo, z_hi = surface_home - MOUNT_BELOW, max(highest, target) + MARGIN
    cx, cz = (x_lo + x_hi) / 2, (z_lo + z_hi) / 2
    tan_v = math.tan(math.radians(FOV_DEG / 2))
    distance = 1.08 * max((x_hi - x_lo) / 2 / (SCENE_WIDTH * tan_v * ASPECT), (z_hi - z_lo) / 2 / tan_v)
    # From the front (−y), a little above the box's centre, looking straight ahead at a point
    # left of it, so that the box stands at SCENE_CENTRE of the page's width.
    look_x = cx - (2 * SCENE_CENTRE - 1) * distance * tan_v * ASPECT
    meshcat.SetCameraPose(np.array([look_x, -distance, cz + 0.15 * distance]),
                          np.array([look_x, 0.0, cz]))
    meshcat.SetObject(f"{ROOT}/apex_target", Box(*APEX_LINE), TARGET_RGBA)
    meshcat.SetTransform(f"{ROOT}/apex_target", RigidTransform([0.0, 0.0, target]))
    if path is not None and path.shape[1] >= 2:
        meshcat.SetLine(f"{ROOT}/trail", path, 1.0, TRAIL_RGBA)
    return dict(box=(x_lo, x_hi, z_lo, z_hi), highest=highest, distance=distance)


def _data(x) -> str:
    """A value as the JSON has it, for a data-* attribute."""
    return html.escape(json.dumps(x, allow_nan=False), quote=True)


def juggle_table(rows: list[dict], *, method: str, budget: int, consecutive: int, stop_reason: str,
                 message: str, apex_height: float) -> str:
    """The overlay: the result, then a row per hit (the values in data-*, as the JSON's)."""
    learning = "no learning (the model's command)" if method == "none" else f"{method} learning"
    why = stop_reason + (f": {message}" if message else "")
    head = (f"<b>juggle, {html.escape(learning)}</b>: <span id='juggle-result' "
            f"data-consecutive-hits='{consecutive}' data-stop-reason='{_data(stop_reason)}'>"
            f"{consecutive} consecutive hits of {budget} ({html.escape(why)})</span><br>"
            f"desired apex {apex_height:.2f} m above the impact plane (the red line); "
            "the orange line: the ball's path")
    body = []
    for row in rows:
        c, e, p = row["c"], row["e"], row["p"]
        landing = None if p is None else p[1:]
        body.append(
            f"<tr class='hit-row' data-n='{row['n']}' data-status='{_data(row['status'])}' "
            f"data-c='{_data(c)}' data-e-apex='{_data(None if e is None else e[0])}' "
            f"data-landing='{_data(landing)}'>"
            f"<td>{row['n']}</td><td>{c[0]:+.3f}</td><td>{math.degrees(c[1]):+.2f}</td>"
            f"<td>{math.degrees(c[2]):+.2f}</td><td>{cm_text(None if e is None else e[0])}</td>"
            f"<td>{cm_text(None if landing is None else landing[0])}</td>"
            f"<td>{cm_text(None if landing is None else landing[1])}</td>"
            f"<td>{html.escape(row['status'])}</td></tr>")
    table = ("<div style='max-height:45vh;overflow-y:auto;pointer-events:auto'>"
             "<table style='border-collapse:collapse'><tr><th>n</th><th>v_p [m/s]</th><th>α°</th>"
             "<th>β°</th><th>e_apex [cm]</th><th>x [cm]</th><th>y [cm]</th><th>status</th></tr>"
             + "".join(body) + "</table></div>")
    return (f"{head}{table}<i>x, y: where the ball comes down, from the paddle's centre; "
            "the animation replays the whole juggle</i>")
