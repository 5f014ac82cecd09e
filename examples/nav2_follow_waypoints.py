"""Send panav's waypoints to a robot running Nav2 (ROS 2), with nav2_simple_commander.

    python3 examples/nav2_follow_waypoints.py NAV2DIR/waypoints.yaml

Run it where ROS 2 and Nav2 are sourced (this script is not part of panav's package or tests).
BasicNavigator reads no files, so the waypoints are turned into PoseStamped messages in the
``map`` frame and given to ``followWaypoints``. Note: ``goThroughPoses`` takes a
``nav_msgs/Goals`` message (not a list) from ROS 2 Kilted on.
"""
import sys

import yaml
from geometry_msgs.msg import PoseStamped
from nav2_simple_commander.robot_navigator import BasicNavigator, TaskResult
import rclpy


def load_poses(navigator, path):
    with open(path) as fh:
        data = yaml.safe_load(fh)
    poses = []
    for p in data["poses"]:
        msg = PoseStamped()
        msg.header.frame_id = data.get("frame_id", "map")
        msg.header.stamp = navigator.get_clock().now().to_msg()
        msg.pose.position.x = float(p["position"]["x"])
        msg.pose.position.y = float(p["position"]["y"])
        msg.pose.position.z = float(p["position"]["z"])
        for axis in "xyzw":
            setattr(msg.pose.orientation, axis, float(p["orientation"][axis]))
        poses.append(msg)
    return poses


def main():
    rclpy.init()
    nav = BasicNavigator()
    nav.waitUntilNav2Active()
    poses = load_poses(nav, sys.argv[1] if len(sys.argv) > 1 else "waypoints.yaml")
    nav.followWaypoints(poses)
    while not nav.isTaskComplete():
        feedback = nav.getFeedback()
        if feedback:
            print(f"waypoint {feedback.current_waypoint + 1} of {len(poses)}")
    result = nav.getResult()
    print("arrived" if result == TaskResult.SUCCEEDED else f"stopped: {result}")
    rclpy.shutdown()


if __name__ == "__main__":
    main()
