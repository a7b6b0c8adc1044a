"""A replay worth watching: the throw (or a learning session) framed in one Meshcat scene.

``frame_scene`` sets the camera so that the shoulder, the whole flight and the plate are in
view, whitens the background and marks the target (and, for a session, its tolerance band)
on the plate. ``draw_throw`` draws one throw's ball path as a ribbon in the flight's x–z
plane and marks its hit on the plate. ``with_overlay`` puts the readings in a text overlay
of the page that ``Meshcat.StaticHtml()`` returns (Meshcat has no text primitive).

The ball's path comes from the ball loggers (``ThrowTask.last_ball_path``: on the fast path
the swing diagram's, then the flight diagram's), which exist only when the task has a
Meshcat; they sample at the sensors' instants, so the numbers are those of the task without.
"""

from __future__ import annotations

import html
import math

import numpy as np
from pydrake.geometry import Box, Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform

from diagrams.results import ThrowResult
from diagrams.scenario import Scenario

ROOT = "/replay"
WHITE = [1.0, 1.0, 1.0]
TARGET_RGBA = Rgba(0.85, 0.05, 0.05, 1.0)  # the target line on the plate: red
BAND_RGBA = Rgba(0.1, 0.75, 0.2, 0.45)  # the tolerance band: translucent green
READING_RGBA = Rgba(0.05, 0.05, 0.05, 1.0)  # the camera's reading: a black tick
PATH_RGBA = Rgba(0.95, 0.45, 0.0, 1.0)  # a single throw's path: orange
RIBBON_WIDTH = 0.035  # [m]
# The session's colours, from the first throw to the last (viridis' anchors).
SESSION_COLOURS = [(0.267, 0.005, 0.329), (0.230, 0.322, 0.546), (0.128, 0.567, 0.551),
                   (0.369, 0.789, 0.383), (0.993, 0.906, 0.144)]
# Meshcat's perspective camera: its vertical field of view [deg], for the framing.
FOV_DEG = 75.0
ASPECT = 1.5  # the window the framing is made for (e.g. 1200 × 800)
# Softer lights than Meshcat's defaults, whose spot and point lights near the shoulder wash
# a path's colour out to white: the colours on screen stay the colours drawn.
LIGHTS = {"SpotLight": 0.0, "PointLightNegativeX": 0.15, "PointLightPositiveX": 0.15,
          "AmbientLight": 2.8}


def session_colour(k: int, total: int) -> Rgba:
    """The colour of the k-th (from 0) of total throws: viridis, dark purple to yellow."""
    s = 0.0 if total <= 1 else min(max(k / (total - 1), 0.0), 1.0)
    x = s * (len(SESSION_COLOURS) - 1)
    k = min(int(x), len(SESSION_COLOURS) - 2)
    a, b = np.array(SESSION_COLOURS[k]), np.array(SESSION_COLOURS[k + 1])
    r, g, bl = a + (x - k) * (b - a)
    return Rgba(float(r), float(g), float(bl), 1.0)


def frame_scene(meshcat: Meshcat, scenario: Scenario, *, tolerance: float | None = None,
                paths=()) -> None:
    """The camera on the shoulder, the flight and the plate; the target (and its band)."""
    plate_x, target = scenario.target.plate_x, scenario.target.height
    meshcat.SetProperty("/Background/<object>", "top_color", WHITE)
    meshcat.SetProperty("/Background/<object>", "bottom_color", WHITE)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    for light, intensity in LIGHTS.items():
        meshcat.SetProperty(f"/Lights/{light}/<object>", "intensity", intensity)
    # The box to frame in the x–z plane: the arm's reach, the plate, the paths' extent.
    x_lo, x_hi, z_lo, z_hi = -1.0, plate_x + 1.0, min(target, -0.9) - 0.6, 1.0
    for p in paths:
        if p is not None and p.shape[1]:
            z_lo = min(z_lo, float(np.min(p[2])) - 0.3)
            z_hi = max(z_hi, float(np.max(p[2])) + 0.3)
    z_lo, z_hi = max(z_lo, -4.0), min(z_hi, 4.0)
    cx, cz = (x_lo + x_hi) / 2, (z_lo + z_hi) / 2
    tan_v = math.tan(math.radians(FOV_DEG / 2))
    distance = 1.08 * max((x_hi - x_lo) / 2 / (tan_v * ASPECT), (z_hi - z_lo) / 2 / tan_v)
    # From the front (−y), a little above, looking at the box's centre.
    meshcat.SetCameraPose(np.array([cx, -distance, cz + 0.15 * distance]),
                          np.array([cx, 0.0, cz]))
    meshcat.SetObject(f"{ROOT}/target", Box(0.004, 1.5, 0.012), TARGET_RGBA)
    meshcat.SetTransform(f"{ROOT}/target", RigidTransform([plate_x - 0.006, 0.0, target]))
    if tolerance is not None:
        meshcat.SetObject(f"{ROOT}/band", Box(0.002, 1.5, 2 * tolerance), BAND_RGBA)
        meshcat.SetTransform(f"{ROOT}/band", RigidTransform([plate_x - 0.002, 0.0, target]))


def ribbon(path: np.ndarray, width: float = RIBBON_WIDTH):
    """A flat strip along path (3×N, in the x–z plane) facing ±y: (vertices, faces)."""
    p = np.asarray(path, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=1), axis=0) > 1e-4])
    p = p[:, keep]
    if p.shape[1] < 2:
        return None
    t = np.gradient(p, axis=1)
    t /= np.maximum(np.linalg.norm(t, axis=0), 1e-12)
    normal = np.vstack([-t[2], np.zeros_like(t[0]), t[0]])  # ⊥ the tangent, in the x–z plane
    n = p.shape[1]
    vertices = np.empty((3, 2 * n))
    vertices[:, 0::2] = p + width / 2 * normal
    vertices[:, 1::2] = p - width / 2 * normal
    i = np.arange(n - 1)
    faces = np.hstack([np.vstack([2 * i, 2 * i + 1, 2 * i + 2]),
                       np.vstack([2 * i + 1, 2 * i + 3, 2 * i + 2])]).astype(np.int32)
    return vertices, faces


def draw_throw(meshcat: Meshcat, name: str, path, result: ThrowResult, scenario: Scenario,
               rgba: Rgba = PATH_RGBA, *, y: float = 0.0) -> None:
    """The throw's ball path (a ribbon) and its hit on the plate: a sphere where the ball
    touched, a black tick at the camera's reading. y shifts it all toward the camera (−y),
    so that the paths of a session do not fight for the same pixels."""
    meshcat.SetTransform(f"{ROOT}/{name}", RigidTransform([0.0, y, 0.0]))
    if path is not None and (mesh := ribbon(path)) is not None:
        meshcat.SetTriangleMesh(f"{ROOT}/{name}/path", mesh[0], mesh[1], rgba)
    plate_x = scenario.target.plate_x
    if result.hit_height_true is not None:
        meshcat.SetObject(f"{ROOT}/{name}/hit", Sphere(0.06), rgba)
        meshcat.SetTransform(f"{ROOT}/{name}/hit",
                             RigidTransform([plate_x - 0.03, 0.0, result.hit_height_true]))
    if result.hit_height is not None:
        meshcat.SetObject(f"{ROOT}/{name}/reading", Box(0.01, 0.3, 0.012), READING_RGBA)
        meshcat.SetTransform(f"{ROOT}/{name}/reading",
                             RigidTransform([plate_x - 0.01, 0.0, result.hit_height]))


def _cm(x) -> str:
    return "—" if x is None else f"{x * 100:+.1f} cm"


def _m(x) -> str:
    return "—" if x is None else f"{x:+.3f} m"


def throw_lines(result: ThrowResult) -> list[str]:
    """The overlay's text of one throw."""
    lines = [f"c = {result.command * 1e3:.1f} ms · {result.status}"]
    if result.hit_height is not None:
        lines.append(f"reading {_m(result.hit_height)} (true {_m(result.hit_height_true)}), "
                     f"target {_m(result.target_height)}")
        lines.append(f"error {_cm(result.error)}")
    elif result.message:
        lines.append(result.message[:120])
    return lines


def session_table(rows: list[dict], *, method: str, target: float, tolerance: float,
                  stop_reason: str, converged_at) -> str:
    """The overlay of a session: a heading and one row per throw, in its path's colour."""
    total = len(rows)
    body = []
    for k, row in enumerate(rows):
        c = session_colour(k, total)
        swatch = (f"<span style='display:inline-block;width:0.9em;height:0.9em;"
                  f"background:rgb({c.r() * 255:.0f},{c.g() * 255:.0f},{c.b() * 255:.0f})'></span>")
        body.append(f"<tr><td>{swatch} {row['n']}</td><td>{row['command_ms']:.1f}</td>"
                    f"<td>{html.escape(_cm(row['error_m']))}</td>"
                    f"<td>{html.escape(row['status'])}</td></tr>")
    done = f"within tolerance at throw {converged_at}" if converged_at else stop_reason
    head = (f"<b>{html.escape(method)}-model learning</b>, target {_m(target)}, "
            f"tolerance ±{tolerance * 100:.2g} cm (green band): {html.escape(done)}")
    return (f"{head}<table style='border-collapse:collapse'>"
            "<tr><th>n</th><th>c [ms]</th><th>e</th><th>status</th></tr>"
            + "".join(body) + "</table><i>the animation replays the last throw</i>")


def with_overlay(page: str, overlay_html: str, title: str) -> str:
    """Meshcat's static page with a text overlay (top left) and a title."""
    style = ("position:fixed;bottom:8px;left:8px;z-index:10;padding:6px 10px;"
             "background:rgba(255,255,255,0.85);border:1px solid #999;"
             "font:14px/1.35 sans-serif;color:#111;pointer-events:none")
    style_cells = "<style>#throw-overlay td, #throw-overlay th {padding:0 0.5em}</style>"
    div = f"{style_cells}<div id='throw-overlay' style='{style}'>{overlay_html}</div>\n"
    page = page.replace("<title>Drake MeshCat</title>",
                        f"<title>{html.escape(title)}</title>", 1)
    at = page.rfind("</body>")
    return page[:at] + div + page[at:] if at >= 0 else page + div
