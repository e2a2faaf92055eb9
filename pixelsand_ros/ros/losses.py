"""Messages the middleware lost on their way to the node, counted per topic.

A callback can count only what arrives. What a reliable publisher's own history discarded
before the node took it, or what a best-effort link dropped, the RMW reports as lost
(rclpy's message-lost event; Fast DDS and Cyclone DDS report it): each subscription made
here adds it to a ``*_lost`` counter of ``~/stats``, and /diagnostics warns while any grows.
A subscription's own KEEP_LAST history replaces old messages without a report, which is why
the topics where every message counts keep them all (KEEP_ALL).
"""

from __future__ import annotations

from typing import Callable

from rclpy.event_handler import QoSMessageLostInfo, SubscriptionEventCallbacks, UnsupportedEventTypeError

from .refusals import WARN_THROTTLE_S

#: the counter of each subscription that can lose messages
LOST = {"~/explosion": "explosions_lost", "~/image_mouse_left": "clicks_lost", "~/force": "forces_lost",
        "~/imu": "imu_lost", "~/reset_image": "reset_images_lost", "~/walls": "walls_lost",
        "~/bodies/": "footprints_lost", "follow": "poses_lost"}    # (follow: the topics elements follow)


def lost_counter(topic: str) -> str:
    """The counter of ``topic`` (one for all of ``~/bodies/*``)."""
    return LOST["~/bodies/" if topic.startswith("~/bodies/") else topic]


def subscribe(node, msg_type, topic: str, callback: Callable, qos, counters: dict[str, int],
              counter: str | None = None, **kwargs):
    """``node.create_subscription`` whose lost messages, as the RMW reports them, are counted in
    ``counter`` (default :func:`lost_counter`) and warned about (throttled)."""
    counter, logger = counter or lost_counter(topic), node.get_logger()

    def on_lost(info: QoSMessageLostInfo) -> None:
        counters[counter] += info.total_count_change
        logger.warn(f"{topic}: the middleware lost {info.total_count} messages so far ({counter}); a publisher "
                    "keeps them all with reliable delivery and KEEP_ALL history (or a depth above its bursts)",
                    throttle_duration_sec=WARN_THROTTLE_S)

    try:
        return node.create_subscription(msg_type, topic, callback, qos, **kwargs,
                                        event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost))
    except UnsupportedEventTypeError:    # an RMW that does not report it: counted as 0
        return node.create_subscription(msg_type, topic, callback, qos, **kwargs)
