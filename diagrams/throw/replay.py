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

from diagrams.replay_page import ASPECT, FOV_DEG, ROOT, TARGET_RGBA, cm_text, style_scene
from diagrams.throw.results import ThrowResult
from diagrams.throw.scenario import Scenario

BAND_RGBA = Rgba(0.1, 0.75, 0.2, 0.45)  # the tolerance band: translucent green
READING_RGBA = Rgba(0.05, 0.05, 0.05, 1.0)  # the camera's reading: a black tick
PATH_RGBA = Rgba(0.95, 0.45, 0.0, 1.0)  # a single throw's path: orange
RIBBON_WIDTH = 0.035  # [m]
TARGET_DOT = 0.02  # the side of the m = 2 target's red point on the plate [m]
TARGET_ARM = 0.3  # the length of the thin red cross through it [m]
# The session's colours, from the first throw to the last (viridis' anchors).
SESSION_COLOURS = [(0.267, 0.005, 0.329), (0.230, 0.322, 0.546), (0.128, 0.567, 0.551),
                   (0.369, 0.789, 0.383), (0.993, 0.906, 0.144)]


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
    style_scene(meshcat)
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
    for name, size, centre, rgba in plate_marks(scenario, tolerance):
        meshcat.SetObject(f"{ROOT}/{name}", Box(*size), rgba)
        meshcat.SetTransform(f"{ROOT}/{name}", RigidTransform(centre))


def plate_marks(scenario: Scenario, tolerance: float | None = None):
    """The target and its tolerance on the plate's face, as boxes: (name, size (x, y, z) [m],
    centre [m], colour). m = 1: the target height is a red line across the plate, the band
    |e| ≤ tol a green strip of height 2·tol. m = 2: the target (height, lateral) is a red
    point and the tolerance ‖e‖∞ ≤ tol a green square of side 2·tol about it, as the success
    test is."""
    target = scenario.target
    plate_x, z = target.plate_x, target.height
    if target.commands == 2:
        y = target.lateral
        # The point, and thin red arms through it (they reach past the hits' spheres).
        marks = [("target", (0.004, TARGET_DOT, TARGET_DOT), (plate_x - 0.006, y, z), TARGET_RGBA),
                 ("target_arm_y", (0.003, TARGET_ARM, 0.004), (plate_x - 0.005, y, z), TARGET_RGBA),
                 ("target_arm_z", (0.003, 0.004, TARGET_ARM), (plate_x - 0.005, y, z), TARGET_RGBA)]
        if tolerance is not None:
            marks.append(("band", (0.002, 2 * tolerance, 2 * tolerance), (plate_x - 0.002, y, z),
                          BAND_RGBA))
        return marks
    marks = [("target", (0.004, 1.5, 0.012), (plate_x - 0.006, 0.0, z), TARGET_RGBA)]
    if tolerance is not None:
        marks.append(("band", (0.002, 1.5, 2 * tolerance), (plate_x - 0.002, 0.0, z), BAND_RGBA))
    return marks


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
    plate_x = scenario.target.plate_x
    m2 = scenario.target.commands == 2  # the hit and the reading where they are across the plate
    # m = 1: the whole throw shifted by y (its lateral place means nothing); m = 2: only its
    # path, the hit and the reading stay at their lateral places on the plate.
    meshcat.SetTransform(f"{ROOT}/{name}", RigidTransform([0.0, 0.0 if m2 else y, 0.0]))
    if path is not None and (mesh := ribbon(path)) is not None:
        meshcat.SetTriangleMesh(f"{ROOT}/{name}/path", mesh[0], mesh[1], rgba)
        if m2:
            meshcat.SetTransform(f"{ROOT}/{name}/path", RigidTransform([0.0, y, 0.0]))
    if result.hit_height_true is not None:
        y_true = (result.hit_lateral_true or 0.0) if m2 else 0.0
        meshcat.SetObject(f"{ROOT}/{name}/hit", Sphere(0.06), rgba)
        meshcat.SetTransform(f"{ROOT}/{name}/hit",
                             RigidTransform([plate_x - 0.03, y_true, result.hit_height_true]))
    if result.hit_height is not None:
        # m = 1: a tick across the plate at the reading's height; m = 2: a cross at the reading.
        y_read = (result.hit_lateral or 0.0) if m2 else 0.0
        for part, size in ((("reading", (0.01, 0.3, 0.012)),) if not m2 else
                           (("reading", (0.01, 0.1, 0.012)), ("reading_z", (0.01, 0.012, 0.1)))):
            meshcat.SetObject(f"{ROOT}/{name}/{part}", Box(*size), READING_RGBA)
            meshcat.SetTransform(f"{ROOT}/{name}/{part}",
                                 RigidTransform([plate_x - 0.01, y_read, result.hit_height]))


def _m(x) -> str:
    return "—" if x is None else f"{x:+.3f} m"


def throw_lines(result: ThrowResult) -> list[str]:
    """The overlay's text of one throw."""
    lines = [f"c = {result.command * 1e3:.1f} ms · {result.status}"]
    if result.hit_height is not None:
        lines.append(f"reading {_m(result.hit_height)} (true {_m(result.hit_height_true)}), "
                     f"target {_m(result.target_height)}")
        lines.append(f"error {cm_text(result.error, ' cm')}")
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
        lateral = (f"<td>{html.escape(cm_text(row['lateral_error_m'], ' cm'))}</td>"
                   if "lateral_error_m" in row else "")
        body.append(f"<tr><td>{swatch} {row['n']}</td><td>{row['command_ms']:.1f}</td>"
                    f"<td>{html.escape(cm_text(row['error_m'], ' cm'))}</td>{lateral}"
                    f"<td>{html.escape(row['status'])}</td></tr>")
    done = f"within tolerance at throw {converged_at}" if converged_at else stop_reason
    m2 = bool(rows) and "lateral_error_m" in rows[0]
    shape = "green square ‖e‖∞ ≤ tol" if m2 else "green band"
    head = (f"<b>{html.escape(method)}-model learning</b>, target {_m(target)}, "
            f"tolerance ±{tolerance * 100:.2g} cm ({shape}): {html.escape(done)}")
    columns = "<th>e_z</th><th>e_y</th>" if m2 else "<th>e</th>"
    return (f"{head}<table style='border-collapse:collapse'>"
            f"<tr><th>n</th><th>c [ms]</th>{columns}<th>status</th></tr>"
            + "".join(body) + "</table><i>the animation replays the last throw</i>")


CLOSEUP_W, CLOSEUP_H = 330, 250  # the close-up's size on the page [px]
CLOSEUP_SPAN = 4.0  # the close-up shows the target ± this many tolerances (to scale)
CLOSEUP_SPAN_ONE = 0.05  # a single throw's (no tolerance): ± this, or its error's 1.3 × [m]


def _rgb(c: Rgba) -> str:
    return f"rgb({c.r() * 255:.0f},{c.g() * 255:.0f},{c.b() * 255:.0f})"


def _f(x: float) -> str:
    return f"{x:.2f}"


def closeup(results: list[ThrowResult], scenario: Scenario, *,
            tolerance: float | None = None, colours=None) -> str:
    """The close-up of the hits at the plate, an SVG to scale (the same px per metre on both
    axes): the target and its tolerance (m = 1: the line and the band |e| ≤ tol, the throws
    side by side by n; m = 2: the plate's face, the target point and the square ‖e‖∞ ≤ tol),
    each throw's true hit (a dot in its colour) and the camera's reading (black: a tick, or a
    cross for m = 2). The view spans the target ± CLOSEUP_SPAN·tol; a hit beyond it is drawn
    hollow on the edge, at its side. Every mark carries its value in metres (data-*)."""
    target = scenario.target
    m2 = target.commands == 2
    z0, y0 = target.height, (target.lateral if m2 else 0.0)
    if tolerance is not None:
        span = CLOSEUP_SPAN * tolerance
    else:
        errs = [abs(v) for r in results for v in (r.error, r.lateral_error if m2 else None)
                if v is not None]
        span = max([CLOSEUP_SPAN_ONE, *[1.3 * e for e in errs]])
    colours = colours or [PATH_RGBA] * len(results)
    pad_l, pad_r, pad_t, pad_b = 40, 10, 62, 30 if m2 else 20
    side = min(CLOSEUP_W - pad_l - pad_r, CLOSEUP_H - pad_t - pad_b)  # the plotted height [px]
    scale = side / (2 * span)  # [px/m], both axes (m = 2)
    # m = 2: a square, the plate's face to scale; m = 1: the throws side by side across the width.
    width = side if m2 else CLOSEUP_W - pad_l - pad_r
    left, top = pad_l + (CLOSEUP_W - pad_l - pad_r - width) / 2, pad_t
    n = max(len(results), 1)

    def py(z):  # the pixel row of height z (clipped to the view) and whether it was clipped
        v = top + (z0 + span - z) * scale
        return min(max(v, top), top + side), not top <= v <= top + side

    def px_lateral(y):
        v = left + (y - (y0 - span)) * scale
        return min(max(v, left), left + side), not left <= v <= left + side

    def px_n(k):  # m = 1: the throws side by side across the view
        return left + (k + 0.5) * width / n

    out = [f"<svg id='closeup' xmlns='http://www.w3.org/2000/svg' width='{CLOSEUP_W}' "
           f"height='{CLOSEUP_H}' data-px-per-m='{scale!r}' data-top-z='{z0 + span!r}' "
           f"data-target-height='{z0!r}' data-span='{span!r}' data-top-px='{top!r}' "
           f"data-left-px='{left!r}' data-left-y='{y0 - span!r}' "
           f"font-family='sans-serif' font-size='11'>",
           f"<rect x='{_f(left)}' y='{_f(top)}' width='{_f(width)}' height='{_f(side)}' "
           "fill='white' stroke='#444'/>"]
    band, mid_z = "", py(z0)[0]
    if tolerance is not None:
        h = 2 * tolerance * scale
        if m2:
            band = (f"<rect id='closeup-band' x='{_f(px_lateral(y0)[0] - h / 2)}' "
                    f"y='{_f(mid_z - h / 2)}' width='{_f(h)}' height='{_f(h)}' ")
        else:
            band = f"<rect id='closeup-band' x='{_f(left)}' y='{_f(mid_z - h / 2)}' " \
                   f"width='{_f(width)}' height='{_f(h)}' "
        band += (f"fill='{_rgb(BAND_RGBA)}' fill-opacity='0.35' data-tolerance='{tolerance!r}'/>")
        out.append(band)
    red = _rgb(TARGET_RGBA)
    if m2:
        cx = px_lateral(y0)[0]
        out.append(f"<circle id='closeup-target' cx='{_f(cx)}' cy='{_f(mid_z)}' r='3.5' "
                   f"fill='{red}' data-height='{z0!r}' data-lateral='{y0!r}'/>")
    else:
        out.append(f"<line id='closeup-target' x1='{_f(left)}' x2='{_f(left + width)}' "
                   f"y1='{_f(mid_z)}' y2='{_f(mid_z)}' stroke='{red}' stroke-width='1.5' "
                   f"data-height='{z0!r}'/>")
    off = 0
    for k, (r, c) in enumerate(zip(results, colours)):
        if r.hit_height_true is not None:
            cy, clip_z = py(r.hit_height_true)
            if m2:
                cx, clip_y = px_lateral(r.hit_lateral_true if r.hit_lateral_true is not None else y0)
            else:
                cx, clip_y = px_n(k), False
            clipped = clip_z or clip_y
            off += clipped
            fill = "none" if clipped else _rgb(c)
            lateral = f" data-lateral='{r.hit_lateral_true!r}'" if m2 else ""
            out.append(f"<circle class='closeup-hit' cx='{_f(cx)}' cy='{_f(cy)}' r='4' "
                       f"fill='{fill}' stroke='{_rgb(c)}' stroke-width='1.5' data-n='{k}' "
                       f"data-height='{r.hit_height_true!r}'{lateral} "
                       f"data-clipped='{int(clipped)}'/>")
        if r.hit_height is not None:
            cy, clip_z = py(r.hit_height)
            if m2:
                cx, clip_y = px_lateral(r.hit_lateral if r.hit_lateral is not None else y0)
                d = "M-4,0H4M0,-4V4"
            else:
                cx, clip_y = px_n(k), False
                d = "M-7,0H7"
            if not (clip_z or clip_y):
                lateral = f" data-lateral='{r.hit_lateral!r}'" if m2 else ""
                out.append(f"<path class='closeup-reading' transform='translate({_f(cx)},{_f(cy)})' "
                           f"d='{d}' stroke='black' stroke-width='1.5' data-n='{k}' "
                           f"data-height='{r.hit_height!r}'{lateral}/>")
    # The axes: e in cm from the target, at −span, −tol, 0, +tol, +span.
    ticks = sorted({-span, span, 0.0} | ({-tolerance, tolerance} if tolerance else set()))
    for t in ticks:
        y = top + (span - t) * scale
        out.append(f"<text x='{_f(left - 4)}' y='{_f(y + 4)}' text-anchor='end'>"
                   f"{t * 100:+.0f}</text>")
        if m2:
            x = left + (span + t) * scale
            out.append(f"<text x='{_f(x)}' y='{_f(top + side + 13)}' text-anchor='middle'>"
                       f"{t * 100:+.0f}</text>")
    ylabel = "z − target [cm]"
    out.append(f"<text transform='translate(11,{_f(top + side / 2)}) rotate(-90)' "
               f"text-anchor='middle'>{ylabel}</text>")
    xlabel = ("lateral y − target [cm]" if m2 else
              "the throw" if len(results) == 1 else f"throw n = 0 … {len(results) - 1}")
    out.append(f"<text x='{_f(left + width / 2)}' y='{_f(CLOSEUP_H - 4)}' "
               f"text-anchor='middle'>{xlabel}</text>")
    what = "the plate's face" if m2 else "the hits"
    tol = "" if tolerance is None else (f", ±{tolerance * 100:g} cm " + ("square" if m2 else "band"))
    head = f"close-up of {what}, to scale{tol}"
    out.append(f"<text x='4' y='13' font-weight='bold'>{html.escape(head)}</text>")
    notes = ["dot: where the ball touched · black " + ("cross" if m2 else "tick")
             + ": the camera's reading"]
    missed = [r.status for r in results if r.hit_height_true is None]
    if missed:  # a miss is an outcome: said in the close-up, not left as an empty view
        notes.append(f"{len(missed)} without a hit on the plate ({', '.join(sorted(set(missed)))})")
    if off:
        notes.append(f"{off} hit{'s' if off > 1 else ''} beyond ±{span * 100:g} cm: hollow, at the edge")
    for i, note in enumerate(notes):
        out.append(f"<text x='4' y='{27 + 12 * i}' font-size='10'>{html.escape(note)}</text>")
    out.append("</svg>")
    return "".join(out)


