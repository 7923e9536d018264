"""Benchmark of track_node: lockstep round trips per second, timer-mode real-time factor.

Starts the installed executable (found through the ament index; set
AMENT_PREFIX_PATH to the venv) on the default Green matrix from the cache, and
talks to it over ROS 2 on localhost. Not a test: it prints what it measures.

The lockstep round trip is measured for each of the node's executors (parameter
``executor``: rclpy's SingleThreadedExecutor and rclpy.experimental's
EventsExecutor) in the same run, alternating them ``--rounds`` times; the client
spins its own EventsExecutor (``--client-executor`` to change it).

    AMENT_PREFIX_PATH=$PWD/.venv ROS_DOMAIN_ID=42 .venv/bin/python bench/bench_node.py
"""

import argparse
import os
import statistics
import subprocess
import time
from pathlib import Path

import rclpy
from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time

from wheelrail_ros.model import parameters
from wheelrail_ros.model.green_matrix import cached_green_matrix

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def make_executor(kind):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def start_node(params):
    exe = Path(get_package_prefix("wheelrail_ros")) / "lib" / "wheelrail_ros" / "track_node"
    args = [str(exe), "--ros-args"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    env = dict(os.environ, **dict(kv.split("=", 1) for kv in NODE_ENV))
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


EXECUTOR = None  # the client's
NODE_ENV = []  # KEY=VALUE for the node's environment only


def wait(node, condition, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not condition():
        EXECUTOR.spin_once(timeout_sec=0.01)
    return condition()


def round_trips(client, matrix, executor, topics, message, n):  # noqa: ANN001, ANN201
    """Times of n lockstep round trips: publish ``message(k)``, wait for the k-th answer.

    ``topics``: (request type, request topic, answer type, answer topic).
    """
    req_type, req_topic, ans_type, ans_topic = topics
    proc = start_node({"green_matrix_file": matrix, "stepping_mode": "lockstep",
                       "executor": executor})
    answers = []
    sub = client.create_subscription(ans_type, ans_topic, answers.append, QOS)
    pub = client.create_publisher(req_type, req_topic, QOS)
    try:
        assert wait(client, lambda: client.count_subscribers(req_topic) > 0
                    and client.count_publishers(ans_topic) > 0, 60)
        wait(client, lambda: False, 1.0)
        times = []
        for k in range(1, n + 1):
            msg = message(k)
            t0 = time.perf_counter()
            pub.publish(msg)
            assert wait(client, lambda k=k: len(answers) >= k, 10)
            times.append(time.perf_counter() - t0)
        return times
    finally:
        client.destroy_subscription(sub)
        client.destroy_publisher(pub)
        proc.terminate()
        proc.wait(20)


def lockstep(client, matrix, steps_per_request, n_requests, executor):
    dt = 25e-6

    def build(k):  # noqa: ANN001, ANN202
        msg = PointStamped()
        t = k * steps_per_request * dt
        msg.header.stamp = Time(seconds=t).to_msg()
        msg.point.x = 24.0 * t
        return msg

    topics = (PointStamped, "wheel_position", WrenchStamped, "contact_force")
    return round_trips(client, matrix, executor, topics, build, n_requests)


def lockstep_batch(client, matrix, steps_per_row, rows_per_batch, n_batches, executor):
    """Round trips of lockstep_batch: rows_per_batch rows of steps_per_row steps each."""
    from std_msgs.msg import Float64MultiArray

    dt = 25e-6

    def build(k):  # noqa: ANN001, ANN202
        data = []
        for q in range(rows_per_batch):
            row = (k - 1) * rows_per_batch + q + 1
            data += [row * steps_per_row * dt, 100e3]
        return Float64MultiArray(data=data)

    topics = (Float64MultiArray, "lockstep_batch", Float64MultiArray, "contact_force_batch")
    return round_trips(client, matrix, executor, topics, build, n_batches)


def timer_mode(client, matrix, seconds):
    proc = start_node({"green_matrix_file": matrix, "stepping_mode": "timer",
                       "diagnostics_period": 1.0})
    values = []

    def on_diag(msg):
        for status in msg.status:
            kv = {v.key: v.value for v in status.values}
            if "real_time_factor" in kv:
                values.append((float(kv["real_time_factor"]),
                               float(kv["compute_real_time_factor"])))

    sub = client.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    try:
        wait(client, lambda: len(values) >= 2 + seconds, 60 + seconds)
        return values[2:]  # skip the start-up periods
    finally:
        client.destroy_subscription(sub)
        proc.terminate()
        proc.wait(20)


def main():
    global EXECUTOR
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=300)
    ap.add_argument("--steps", type=int, default=40, help="steps of 25 us per request")
    ap.add_argument("--seconds", type=int, default=5, help="timer-mode measurement")
    ap.add_argument("--rounds", type=int, default=2, help="alternations of the executors")
    ap.add_argument("--client-executor", choices=("events", "single_threaded"),
                    default="events")
    ap.add_argument("--no-timer", action="store_true", help="skip the timer-mode run")
    ap.add_argument("--batch", type=int, default=0, metavar="K",
                    help="also K rows per lockstep_batch message (events executor)")
    ap.add_argument("--node-env", action="append", default=[], metavar="KEY=VALUE",
                    help="environment of the node only, e.g. FASTDDS_BUILTIN_TRANSPORTS=UDPv4")
    args = ap.parse_args()
    NODE_ENV[:] = args.node_env
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    _, path = cached_green_matrix(parameters.preset("uic60").track)
    rclpy.init()
    client = Node("bench_client")
    EXECUTOR = make_executor(args.client_executor)
    EXECUTOR.add_node(client)
    try:
        sim = args.steps * 25e-6
        print(f"default matrix {path.name}, cpu_count {os.cpu_count()}, load average "
              f"{os.getloadavg()[0]:.2f}, client executor {args.client_executor}")
        print(f"lockstep: {args.requests} round trips of {args.steps} steps ({sim * 1e3:g} ms)")
        results = {"single_threaded": [], "events": []}
        for _ in range(args.rounds):
            for kind in results:
                results[kind] += lockstep(client, str(path), args.steps, args.requests, kind)
        for kind, times in results.items():
            median = statistics.median(times)
            print(f"  node executor {kind:15s}: median {median * 1e3:.3f} ms, best "
                  f"{min(times) * 1e3:.3f} ms per round trip -> {1 / median:.0f} round "
                  f"trips/s, {sim / median:.2f}x real time")
        if args.batch:
            times = []
            for _ in range(args.rounds):
                times += lockstep_batch(client, str(path), args.steps, args.batch,
                                        max(1, args.requests // args.batch), "events")
            median = statistics.median(times)
            print(f"lockstep_batch: {len(times)} round trips of {args.batch} rows of "
                  f"{args.steps} steps: median {median * 1e3:.3f} ms -> "
                  f"{args.batch / median:.0f} rows/s, {args.batch * sim / median:.2f}x real time")
        if args.no_timer:
            return
        rtf = timer_mode(client, str(path), args.seconds)
        print(f"timer mode (400 steps x 100 Hz, real time target), {len(rtf)} periods:")
        print("  real-time factor (simulated/wall): "
              + ", ".join(f"{a:.3f}" for a, _ in rtf))
        print("  compute real-time factor (simulated/CPU in the stepper): "
              + ", ".join(f"{b:.1f}" for _, b in rtf))
    finally:
        EXECUTOR.shutdown()
        client.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
