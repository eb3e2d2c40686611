"""The floor of any Python ROS 2 node here: a raw LaserScan in, a small String out (for ``bench_ros.py``).

    python benchmarks/ros_echo.py --executor events|single
"""

from __future__ import annotations

import argparse


def main() -> None:
    """Spin an echo node until SIGINT."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--executor", choices=("single", "events"), default="single")
    args = ap.parse_args()
    import rclpy
    import rclpy.serialization
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String

    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("pomona_echo")
    pub = node.create_publisher(String, "echo", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    reply = rclpy.serialization.serialize_message(String(data="present 1 unique 1"))
    node.create_subscription(LaserScan, "scan", lambda raw: pub.publish(reply), qos_profile_sensor_data, raw=True)
    import signal

    from pomona.ros.main import _interrupt, make_executor

    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    ex = make_executor(args.executor)  # spun exactly as pomona.ros.main.run_node spins a node
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
