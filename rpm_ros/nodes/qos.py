"""QoS profiles (reliable raw frames, latched configuration and map); per-radar subscriptions."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


# four seconds of frames at 10 Hz (the SAR node's queue_seconds): a KEEP_LAST history overwrites
# what its reader has not taken yet, reliable or not, so a SAR node whose executor is held up that
# long (a save, a busy core, a start-up) loses none; the memory (up to 12.6 MB a frame) is taken
# only while frames wait
RAW_FRAMES = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=40,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
ODOMETRY = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
ODOMETRY_BEST_EFFORT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
# per-frame messages (frame_info, chirp_poses, sar_update): deep enough that a node busy for a few
# seconds loses nothing (a KEEP_LAST history overwrites what its reader has not taken yet)
UPDATES = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def publisher(node, msg_type, topic: str, profile):
    """
    Return ``node``'s publisher on ``topic``, without rclpy's default event handlers.

    rclpy gives every publisher two (a reader with incompatible QoS or type), and the executor
    polls each in Python at every wake-up: for the graph's 20 publishers in one process, over a
    third of a wake-up's cost. A reader whose QoS or type does not match reports it on its own
    side (rclpy, rclcpp and RViz log it there); the subscriptions keep theirs.
    """
    from rclpy.event_handler import PublisherEventCallbacks

    return node.create_publisher(
        msg_type, topic, profile,
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False),
    )


def without_publisher_events(node) -> None:
    """Remove the default event handlers of ``node``'s publishers (rclpy's /parameter_events)."""
    for pub in node.publishers:
        for handler in pub.event_handlers:
            node.remove_waitable(handler)
            handler.destroy()
        pub.event_handlers = []


def steady_clock():
    """
    Return a steady-time clock for the nodes' timers.

    A played bag's /clock stops at its end; the work must not.
    """
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def radar_subscription(node, radar: str, msg_type, topic: str, handler, profile: QoSProfile):
    """
    Subscribe ``node`` to ``<radar>/<topic>``; ``handler(radar, msg)`` gets each message.

    The name is relative, so the node's namespace and remapping apply; each subscription has a
    callback group of its own.
    """
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

    return node.create_subscription(
        msg_type,
        f'{radar}/{topic}',
        lambda msg: handler(radar, msg),
        profile,
        callback_group=MutuallyExclusiveCallbackGroup(),
    )


def frames_in(seconds: float, profiles, radars: int) -> int:
    """
    Return how many frames ``seconds`` [s] of the radars' frames hold (at least 1).

    From the chirp profiles' frame periods; 10 Hz for each of ``radars`` whose profile has not
    arrived yet.
    """
    import math

    known = list(profiles)
    rate = sum(1.0 / p.frame_period for p in known) + 10.0 * max(radars - len(known), 0)
    return max(1, math.ceil(seconds * rate))
