"""What every task's replay shares: the Meshcat recording a diagram adds, the scene's look
and framing constants, and the standalone page with its overlay."""

from __future__ import annotations

import html

from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba
from pydrake.systems.primitives import LogVectorOutput


def add_recording(builder, scene_graph, meshcat, ball_state, *, publish_period: float,
                  log_period: float, keep_scene: bool = False):
    """With a Meshcat: its visualizer and a logger of the ball's state (``ball_log``), for a
    replay; (None, None) without one, so that a run without a replay has neither. With
    ``keep_scene`` the visualizer does not clear the scene as its simulation starts (a second
    diagram drawn into the same recording)."""
    if meshcat is None:
        return None, None
    params = MeshcatVisualizerParams(publish_period=publish_period)
    if keep_scene:
        params.delete_on_initialization_event = False
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    ball_log = LogVectorOutput(ball_state, builder, log_period)
    ball_log.set_name("ball_log")
    return visualizer, ball_log


ROOT = "/replay"


WHITE = [1.0, 1.0, 1.0]


TARGET_RGBA = Rgba(0.85, 0.05, 0.05, 1.0)  # the target line on the plate: red


# Meshcat's perspective camera: its vertical field of view [deg], for the framing.
FOV_DEG = 75.0


ASPECT = 1.5  # the window the framing is made for (e.g. 1200 × 800)


# Softer lights than Meshcat's defaults, whose spot and point lights near the shoulder wash
# a path's colour out to white: the colours on screen stay the colours drawn.
LIGHTS = {"SpotLight": 0.0, "PointLightNegativeX": 0.15, "PointLightPositiveX": 0.15,
          "AmbientLight": 2.8}


def style_scene(meshcat: Meshcat) -> None:
    """The replays' look: a white background, no grid or axes, soft lights."""
    meshcat.SetProperty("/Background/<object>", "top_color", WHITE)
    meshcat.SetProperty("/Background/<object>", "bottom_color", WHITE)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    for light, intensity in LIGHTS.items():
        meshcat.SetProperty(f"/Lights/{light}/<object>", "intensity", intensity)


def with_overlay(page: str, overlay_html: str, title: str, inset_html: str = "") -> str:
    """Meshcat's static page with a text overlay (bottom left), an inset (top left: the
    close-up) and a title."""
    style = ("position:fixed;bottom:8px;left:8px;z-index:10;padding:6px 10px;"
             "background:rgba(255,255,255,0.85);border:1px solid #999;"
             "font:14px/1.35 sans-serif;color:#111;pointer-events:none")
    style_cells = "<style>#throw-overlay td, #throw-overlay th {padding:0 0.5em}</style>"
    div = f"{style_cells}<div id='throw-overlay' style='{style}'>{overlay_html}</div>\n"
    if inset_html:
        inset = ("position:fixed;top:8px;left:8px;z-index:10;background:rgba(255,255,255,0.92);"
                 "border:1px solid #999;line-height:0;pointer-events:none")
        div += f"<div id='throw-inset' style='{inset}'>{inset_html}</div>\n"
    page = page.replace("<title>Drake MeshCat</title>",
                        f"<title>{html.escape(title)}</title>", 1)
    at = page.rfind("</body>")
    return page[:at] + div + page[at:] if at >= 0 else page + div


def cm_text(x, unit: str = "") -> str:
    """A length in metres as signed centimetres to 0.1 (and ``unit``), "—" for None."""
    return "—" if x is None else f"{x * 100:+.1f}{unit}"
