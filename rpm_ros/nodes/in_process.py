"""
Topics between nodes of one process, without DDS.

An :class:`Outlet` hands each message to the handlers of the nodes that take it in process
(:class:`Inlets`), and publishes it by DDS only for readers elsewhere (a recorder, RViz, another
process).

Through DDS each message is built, serialised, copied, deserialised and read, and wakes the
receiving executor once; in process the receiver's handler runs in the sender's thread with the
arrays themselves. ``graph.link_in_process`` pairs the outlets and inlets that name the same
topic, by resolved name, so remapping still decides who hears what.
"""

from __future__ import annotations

from rpm_ros.nodes import qos


class Outlet:
    """A publisher and the handlers in this process that take its messages directly."""

    def __init__(self, publisher, to_message=None) -> None:
        """``to_message(handed)``: the DDS message of what :meth:`publish` hands (default: it)."""
        self.publisher = publisher
        self.to_message = to_message
        self.sinks: list = []

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    def dds_readers(self) -> int:
        """Return the subscriptions DDS matched to the topic (the in-process ones are not)."""
        return self.publisher.get_subscription_count()

    def readers(self) -> int:
        """Return who reads the topic: DDS readers and the handlers in this process."""
        return self.dds_readers() + len(self.sinks)

    def publish(self, handed) -> None:
        """
        Hand ``handed`` to each handler in this process, then publish it where DDS has readers.

        A volatile topic's message that no reader has matched is lost anyway: with none, no
        message is built.
        """
        for sink in self.sinks:
            sink(handed)
        if self.dds_readers():
            self.publisher.publish(
                self.to_message(handed) if self.to_message is not None else handed
            )


class Inlets:
    """A node's radar subscriptions, each of which a node of this process may feed instead."""

    def __init__(self, node) -> None:
        self.node = node
        self.subs: dict[tuple[str, str], tuple] = {}  # (radar, topic): (subscription, handler)
        self.taken: set[tuple[str, str]] = set()  # fed in process: never subscribed by DDS

    def subscribe(self, radar: str, msg_type, topic: str, handler, profile) -> list:
        """
        Return ``[subscription]`` to ``<radar>/<topic>`` (:func:`qos.radar_subscription`).

        Empty where the topic comes in process.
        """
        if (radar, topic) in self.taken:
            return []
        sub = qos.radar_subscription(self.node, radar, msg_type, topic, handler, profile)
        self.subs[(radar, topic)] = (sub, handler)
        return [sub]

    def of_topic(self, topic: str) -> dict:
        """Return ``{radar: subscription}`` of the subscriptions to ``<radar>/<topic>``."""
        return {r: sub for (r, t), (sub, _) in self.subs.items() if t == topic}

    def take(self, topic_name: str):
        """
        Stop subscribing to the resolved ``topic_name``; return the callable fed instead.

        It calls the subscription's handler while the node is active (as DDS would deliver);
        None where the node does not subscribe to ``topic_name``.
        """
        for key, (sub, handler) in list(self.subs.items()):
            if sub.topic_name != topic_name:
                continue
            del self.subs[key]
            self.taken.add(key)
            self.node.destroy_subscription(sub)
            radar, node = key[0], self.node

            def feed(msg) -> None:
                if node.lifecycle_state == 'active':
                    handler(radar, msg)

            return feed
        return None
