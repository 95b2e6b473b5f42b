"""A picture of the robot for Foxglove or RViz: visualization_msgs/MarkerArray (robot_state_node).

Three markers in one array: the links (LINE_STRIP through the joint origins to the tool
point), the joints (SPHERE_LIST), and every cable segment (LINE_LIST, one colour per
segment from its tension: blue at tau_min, green mid-range, red at tau_max; the segment
tension is L tau0, so capstan friction shows along each cable).  Build cost ~0.3 ms
(dominated by Robot.cable_geometry), so 10 Hz costs < 0.5 % of a core.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .messages import set_stamp


def tension_colour(tension: np.ndarray, low: float, high: float) -> np.ndarray:
    """(k, 4) RGBA: blue -> green -> red over [low, high]; clipped outside."""
    s = np.clip((np.asarray(tension, float) - low) / max(high - low, 1e-9), 0.0, 1.0)
    red = np.clip(2 * s - 1, 0, 1)
    blue = np.clip(1 - 2 * s, 0, 1)
    green = 1 - red - blue
    return np.stack([red, green, blue, np.ones_like(s)], axis=1)


class MarkerBuilder:
    def __init__(self, robot, frame_id: str = 'base'):
        self.robot = robot
        self.frame_id = frame_id
        cables = robot.cables
        self.low, self.high = cables.tension_min, cables.tension_max
        self.segment_a = np.asarray(cables.segment_a)
        self.array = MarkerArray()
        specs = (('links', Marker.LINE_STRIP, 0.025, (0.6, 0.6, 0.65, 1.0)),
                 ('joints', Marker.SPHERE_LIST, 0.05, (0.2, 0.2, 0.25, 1.0)),
                 ('cables', Marker.LINE_LIST, 0.006, (1.0, 1.0, 1.0, 1.0)))
        for k, (ns, kind, width, rgba) in enumerate(specs):
            marker = Marker(ns=ns, id=k, type=kind, action=Marker.ADD)
            marker.header.frame_id = frame_id
            marker.pose.orientation.w = 1.0
            marker.scale.x = marker.scale.y = marker.scale.z = width
            marker.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
            marker.frame_locked = False
            self.array.markers.append(marker)

    def build(self, stamp_ns: int, q, tau0) -> MarkerArray:
        robot = self.robot
        q = np.asarray(q, float)
        geometry = robot.cable_geometry(q)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        chain = [robot.data.oMi[k].translation.copy() for k in range(robot.n + 1)]
        chain.append(robot.end_effector_placement(q).translation)
        links, joints, cables = self.array.markers
        links.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in chain]
        joints.points = links.points[:-1]
        tension = geometry.L @ np.asarray(tau0, float)     # per segment
        colours = tension_colour(tension, self.low, self.high)
        starts = geometry.points[self.segment_a]
        ends = starts + geometry.segment_vectors
        points, colors = [], []
        for a, b, rgba in zip(starts, ends, colours):
            colour = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=1.0)
            points += [Point(x=float(a[0]), y=float(a[1]), z=float(a[2])),
                       Point(x=float(b[0]), y=float(b[1]), z=float(b[2]))]
            colors += [colour, colour]
        cables.points, cables.colors = points, colors
        for marker in self.array.markers:
            set_stamp(marker.header.stamp, stamp_ns)
        return self.array
