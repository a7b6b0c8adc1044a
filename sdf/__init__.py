"""The robot's models, as the ROS-style package ``package://throwing`` (see package.xml).

``arm.sdf`` (written by ``python -m sdf.make_arm``), ``ball.sdf`` and ``plate.sdf`` are
package data, so an installed copy finds them beside this file. The arm's SDF names the
ball's seat as the frame ``ball_seat``; everything else asks the parsed plant for it.
"""

from __future__ import annotations

import pathlib

from pydrake.multibody.parsing import Parser

SDF_DIR = pathlib.Path(__file__).resolve().parent


def make_parser(plant) -> Parser:
    """A strict Parser (a warning is an error) that knows package://throwing."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(SDF_DIR / "package.xml"))
    parser.SetStrictParsing()
    return parser
