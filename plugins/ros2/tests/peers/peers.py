"""rclpy peers for the tines ROS 2 bridge tests: real ROS 2 nodes over Fast DDS.

    python peers.py wrench  --rate 1000 [--seconds S] [--tare-service /ft/tare]
    python peers.py camera  --rate 30 [--color rgb8|bgr8] [--depth 16UC1|32FC1]
    python peers.py arm     [--speed 0.5] [--start X Y Z]
    python peers.py echo    TOPIC TYPE        (prints each message as one JSON line)

Every peer prints one JSON object a line on stdout ("ready" first), flushes, and exits
cleanly on SIGINT/SIGTERM. The domain id comes from ROS_DOMAIN_ID.
"""

import argparse
import json
import math
import signal
import sys
import threading
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy, qos_profile_sensor_data


def say(**kw):
    sys.stdout.write(json.dumps(kw) + "\n")
    sys.stdout.flush()


def stamp_now(node):
    return node.get_clock().now().to_msg()


def stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


RELIABLE = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)


def run_wrench(node, a):
    from geometry_msgs.msg import WrenchStamped
    from std_srvs.srv import Trigger

    pub = node.create_publisher(WrenchStamped, a.topic, qos_profile_sensor_data)
    bias = {"fz": a.bias_z}
    tares = [0]

    def tare(_req, resp):
        bias["fz"] = 0.0
        tares[0] += 1
        resp.success = True
        resp.message = "zeroed"
        say(event="tared", count=tares[0])
        return resp

    if a.tare_service:
        node.create_service(Trigger, a.tare_service, tare)
    # Force above the limit from --push-after s on (a contact), to trip guards.
    t0 = time.time()
    period = 1.0 / a.rate
    seq = 0
    next_t = time.perf_counter()
    say(event="ready", peer="wrench")
    while rclpy.ok() and not stop.is_set():
        now = time.time()
        if a.seconds and now - t0 > a.seconds:
            break
        m = WrenchStamped()
        m.header.stamp = stamp_now(node)
        m.header.frame_id = "ft_sensor"
        m.wrench.torque.x = float(seq)  # the sample's index, to check order and loss
        m.wrench.force.z = bias["fz"] + (a.push_n if a.push_after and now - t0 > a.push_after else 0.0)
        m.wrench.torque.z = 0.01
        pub.publish(m)
        seq += 1
        rclpy.spin_once(node, timeout_sec=0)
        next_t += period
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        else:
            next_t = time.perf_counter()
    say(event="done", published=seq)


def run_camera(node, a):
    from sensor_msgs.msg import Image, CameraInfo
    import struct

    w, h = a.width, a.height
    cpub = node.create_publisher(Image, a.color_topic, qos_profile_sensor_data)
    dpub = node.create_publisher(Image, a.depth_topic, qos_profile_sensor_data)
    ipub = node.create_publisher(CameraInfo, a.info_topic, qos_profile_sensor_data)
    # A test pattern: red rises with x, green with y, blue = 77; depth 0.5 m + 1 mm per column.
    rgb = bytearray()
    for y in range(h):
        for x in range(w):
            rgb += bytes(((x * 255) // max(w - 1, 1), (y * 255) // max(h - 1, 1), 77))
    if a.color == "bgr8":
        px = bytearray()
        for i in range(0, len(rgb), 3):
            px += bytes((rgb[i + 2], rgb[i + 1], rgb[i]))
        color_bytes = bytes(px)
    else:
        color_bytes = bytes(rgb)
    if a.depth == "16UC1":
        depth_bytes = b"".join(struct.pack("<H", 500 + x) for _y in range(h) for x in range(w))
        dstep = 2 * w
    else:
        depth_bytes = b"".join(struct.pack("<f", 0.5 + 0.001 * x) for _y in range(h) for x in range(w))
        dstep = 4 * w
    period = 1.0 / a.rate
    n = 0
    next_t = time.perf_counter()
    say(event="ready", peer="camera")
    while rclpy.ok() and not stop.is_set():
        st = stamp_now(node)
        c = Image(height=h, width=w, encoding=a.color, is_bigendian=0, step=3 * w, data=color_bytes)
        c.header.stamp = st
        c.header.frame_id = "camera_color_optical_frame"
        d = Image(height=h, width=w, encoding=a.depth, is_bigendian=0, step=dstep, data=depth_bytes)
        d.header.stamp = st
        d.header.frame_id = "camera_color_optical_frame"
        info = CameraInfo(height=h, width=w, distortion_model="plumb_bob")
        info.header = c.header
        info.k = [a.fx, 0.0, w / 2.0, 0.0, a.fx, h / 2.0, 0.0, 0.0, 1.0]
        cpub.publish(c)
        dpub.publish(d)
        ipub.publish(info)
        n += 1
        next_t += period
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        else:
            next_t = time.perf_counter()
    say(event="done", published=n)


def run_arm(node, a):
    """Tracks the newest PoseStamped setpoint at up to --speed m/s, or integrates the newest
    TwistStamped (a servo controller), and publishes its pose at 250 Hz. Reports every hold
    (a zero twist) and whether it is moving, so tests can see it stop."""
    from geometry_msgs.msg import PoseStamped, TwistStamped

    pose_pub = node.create_publisher(PoseStamped, a.pose_topic, qos_profile_sensor_data)
    lock = threading.Lock()
    st = {
        "p": list(a.start),
        "q": [0.0, 0.0, 0.0, 1.0],  # x y z w
        "target": None,
        "twist": None,
        "targets": 0,
        "holds": 0,
    }

    def on_target(m):
        with lock:
            st["target"] = [m.pose.position.x, m.pose.position.y, m.pose.position.z]
            o = m.pose.orientation
            st["q"] = [o.x, o.y, o.z, o.w]
            st["twist"] = None
            st["targets"] += 1

    def on_twist(m):
        v = [m.twist.linear.x, m.twist.linear.y, m.twist.linear.z]
        with lock:
            if all(c == 0.0 for c in v) and m.twist.angular.y == 0.0 and m.twist.angular.z == 0.0:
                st["twist"] = None
                st["holds"] += 1
                say(event="hold", holds=st["holds"], p=st["p"])
            else:
                st["twist"] = v
                st["target"] = None

    node.create_subscription(PoseStamped, a.target_topic, on_target, RELIABLE)
    node.create_subscription(TwistStamped, a.twist_topic, on_twist, RELIABLE)
    dt = 0.004
    last_report = 0.0
    say(event="ready", peer="arm")
    next_t = time.perf_counter()
    while rclpy.ok() and not stop.is_set():
        rclpy.spin_once(node, timeout_sec=0)
        with lock:
            p = st["p"]
            moving = False
            if st["twist"] is not None:
                p = [p[i] + st["twist"][i] * dt for i in range(3)]
                moving = True
            elif st["target"] is not None:
                d = [st["target"][i] - p[i] for i in range(3)]
                n = math.sqrt(sum(c * c for c in d))
                step = a.speed * dt
                if n > 1e-9:
                    moving = True
                    p = list(st["target"]) if n <= step else [p[i] + d[i] * step / n for i in range(3)]
            st["p"] = p
            q = st["q"]
        m = PoseStamped()
        m.header.stamp = stamp_now(node)
        m.header.frame_id = a.frame
        m.pose.position.x, m.pose.position.y, m.pose.position.z = p
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = q
        pose_pub.publish(m)
        now = time.time()
        if now - last_report > 0.1:
            last_report = now
            say(event="state", p=p, moving=moving, targets=st["targets"], holds=st["holds"])
        next_t += dt
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        else:
            next_t = time.perf_counter()
    with lock:
        say(event="done", p=st["p"], moving=st["twist"] is not None, targets=st["targets"], holds=st["holds"])


def run_echo(node, a):
    import importlib

    pkg, _, name = a.type.partition("/")
    mod = importlib.import_module(pkg + ".msg")
    cls = getattr(mod, name)

    def on_msg(m):
        if hasattr(m, "data") and isinstance(m.data, str):
            say(event="msg", data=m.data)
        else:
            say(event="msg", repr=str(m)[:200])

    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=50,
    )
    node.create_subscription(cls, a.topic, on_msg, qos)
    say(event="ready", peer="echo")
    while rclpy.ok() and not stop.is_set():
        rclpy.spin_once(node, timeout_sec=0.05)


stop = threading.Event()


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="peer", required=True)
    w = sub.add_parser("wrench")
    w.add_argument("--rate", type=float, default=1000.0)
    w.add_argument("--seconds", type=float, default=0.0)
    w.add_argument("--topic", default="/ft/wrench")
    w.add_argument("--tare-service", default="")
    w.add_argument("--bias-z", type=float, default=0.0)
    w.add_argument("--push-after", type=float, default=0.0)
    w.add_argument("--push-n", type=float, default=20.0)
    c = sub.add_parser("camera")
    c.add_argument("--rate", type=float, default=30.0)
    c.add_argument("--color", default="rgb8", choices=["rgb8", "bgr8"])
    c.add_argument("--depth", default="16UC1", choices=["16UC1", "32FC1"])
    c.add_argument("--width", type=int, default=64)
    c.add_argument("--height", type=int, default=48)
    c.add_argument("--fx", type=float, default=60.0)
    c.add_argument("--color-topic", default="/camera/color/image_raw")
    c.add_argument("--depth-topic", default="/camera/aligned_depth_to_color/image_raw")
    c.add_argument("--info-topic", default="/camera/color/camera_info")
    r = sub.add_parser("arm")
    r.add_argument("--speed", type=float, default=0.5)
    r.add_argument("--start", type=float, nargs=3, default=[0.0, 0.0, 0.3])
    r.add_argument("--frame", default="base_link")
    r.add_argument("--target-topic", default="/arm/target_pose")
    r.add_argument("--twist-topic", default="/arm/target_twist")
    r.add_argument("--pose-topic", default="/arm/pose")
    e = sub.add_parser("echo")
    e.add_argument("topic")
    e.add_argument("type")
    a = ap.parse_args()

    def on_signal(signum, _frame):
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = Node("tines_test_" + a.peer)
    try:
        {"wrench": run_wrench, "camera": run_camera, "arm": run_arm, "echo": run_echo}[a.peer](node, a)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
