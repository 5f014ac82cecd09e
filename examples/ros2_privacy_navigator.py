"""A ROS 2 node that replans a discreet route at 1 Hz from the people a tracker sees (panav.live.Navigator).

    python3 examples/ros2_privacy_navigator.py MAPDIR START GOAL [--at HH:MM] [--occupancy FILE]

Run it where ROS 2 and Nav2 are sourced, with panav[sim] installed (this script is not part of panav's package
or tests: its logic is :class:`panav.live.Navigator`, tested in panav's suite). It

* reads the robot's pose from ``/amcl_pose`` (geometry_msgs/PoseWithCovarianceStamped) and the people from
  ``/people`` (geometry_msgs/PoseArray in the map frame, as a leg or person tracker publishes them; remap it
  to yours);
* once a second gives the people to ``Navigator.observe`` and asks ``Navigator.next_waypoints``;
* sends the waypoints to Nav2's ``follow_waypoints`` action (nav2_msgs/action/FollowWaypoints) at the start
  and whenever the route changes, and holds (cancels, then sends again after the wait) when told to wait.

Poses, people and waypoints are in the robot's map frame: the bundle's stored alignment (``panav align``) is
applied (``robot_frame=True``).
"""
import argparse
import time

import rclpy
from geometry_msgs.msg import PoseArray, PoseStamped, PoseWithCovarianceStamped
from nav2_msgs.action import FollowWaypoints
from rclpy.action import ActionClient
from rclpy.node import Node

from panav.live import LiveOptions, Navigator
from panav.maps import load_bundle
from panav.occupancy import bundle_rooms, clock, load_occupancy, typical_day


def seconds_of_day() -> float:
    t = time.localtime()
    return t.tm_hour * 3600.0 + t.tm_min * 60.0 + t.tm_sec


class PrivacyNavigator(Node):
    def __init__(self, args):
        super().__init__("panav_privacy_navigator")
        bundle = load_bundle(args.mapdir)
        rooms = bundle_rooms(bundle)
        occ = load_occupancy(args.occupancy, rooms) if args.occupancy else typical_day(rooms)
        self.t_offset = (clock(args.at) - seconds_of_day()) if args.at else 0.0  # simulated time of day
        self.nav = Navigator(bundle, args.start, args.goal, t_s=self.now_s(), occupancy=occ,
                             options=LiveOptions(depart_within_s=args.depart_within), robot_frame=True)
        self.pose = None
        self.people = []
        self.resume_at = None
        self.client = ActionClient(self, FollowWaypoints, "follow_waypoints")
        self.create_subscription(PoseWithCovarianceStamped, "amcl_pose", self.on_pose, 10)
        self.create_subscription(PoseArray, "people", self.on_people, 10)
        self.goal = None
        d = self.nav.decision
        self.get_logger().info(f"route {d.route}, leaving after {d.wait_s:.0f} s")
        self.resume_at = time.monotonic() + d.wait_s
        self.pending = d.waypoints_m
        self.create_timer(1.0, self.tick)

    def now_s(self) -> float:
        return seconds_of_day() + self.t_offset

    def on_pose(self, msg):
        self.pose = (msg.pose.pose.position.x, msg.pose.pose.position.y)

    def on_people(self, msg):
        self.people = [(p.position.x, p.position.y) for p in msg.poses]

    def send(self, waypoints):
        poses = []
        for x, y in waypoints:
            p = PoseStamped()
            p.header.frame_id = "map"
            p.header.stamp = self.get_clock().now().to_msg()
            p.pose.position.x, p.pose.position.y = float(x), float(y)
            p.pose.orientation.w = 1.0
            poses.append(p)
        self.client.wait_for_server()
        self.goal = self.client.send_goal_async(FollowWaypoints.Goal(poses=poses))

    def cancel(self):
        if self.goal is not None and self.goal.done():
            self.goal.result().cancel_goal_async()
        self.goal = None

    def tick(self):
        if self.resume_at is not None:  # waiting: before leaving, or holding where it is
            if time.monotonic() < self.resume_at:
                return
            self.send(self.pending)
            self.resume_at = None
            return
        if self.pose is None:
            return
        self.nav.observe(self.people, self.now_s())
        d = self.nav.next_waypoints(self.pose, self.now_s())
        if d.wait_s > 0:
            self.cancel()
            self.pending, self.resume_at = d.waypoints_m, time.monotonic() + d.wait_s
            self.get_logger().info(f"holding {d.wait_s:.0f} s ({d.seconds * 1000:.0f} ms to decide)")
        elif d.changed:
            self.cancel()
            self.send(d.waypoints_m)
            self.get_logger().info(f"route changed to {d.route} ({d.seconds * 1000:.0f} ms to decide)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mapdir")
    ap.add_argument("start")
    ap.add_argument("goal")
    ap.add_argument("--at", help="time of day to plan for, HH:MM (default: now)")
    ap.add_argument("--occupancy", help="occupancy file (YAML; default: the typical day)")
    ap.add_argument("--depart-within", type=float, default=120.0, help="longest wait before leaving [s]")
    args = ap.parse_args()
    rclpy.init()
    node = PrivacyNavigator(args)
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
