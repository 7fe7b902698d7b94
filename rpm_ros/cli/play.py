"""``rpm-ros play BAG``: replay a rosbag2 with /clock (pip-installed ROS 2 has no ``ros2 bag``)."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser(
        'play', help="publish a rosbag2's topics at their recorded pace, with /clock"
    )
    p.add_argument('bag', help='rosbag2 folder or file')
    p.add_argument('--rate', type=float, default=1.0, help='speed factor')
    p.add_argument(
        '--clock',
        action='store_true',
        help="publish /clock from the bag's time (for use_sim_time)",
    )
    p.add_argument(
        '--clock-hz',
        type=float,
        default=40.0,
        help='with --clock, also publish /clock at this rate between messages [Hz, 0 to 1000] '
        '(default 40; 0: only with each message)',
    )
    p.add_argument('--topics', help='comma-separated topics to play (default: all)')
    p.add_argument(
        '--wait-subscribers',
        type=float,
        default=30.0,
        help='wait up to this long until every topic has a subscriber before playing [s] '
        '(default 30)',
    )
    p.add_argument(
        '--no-wait',
        action='store_true',
        help='play at once, without waiting for subscribers (messages sent before a reader '
        'matches are lost)',
    )
    p.set_defaults(run=run)


def run(args) -> int:
    from rpm_ros.nodes.player import play

    n = play(
        args.bag,
        args.rate,
        args.clock,
        args.topics.split(',') if args.topics else None,
        wait_subscribers=0.0 if args.no_wait else args.wait_subscribers,
        clock_hz=args.clock_hz,
    )
    print(f'played {n} messages from {args.bag}')
    return 0
