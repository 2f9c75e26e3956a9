"""QoS event handlers off, for the entities on the hot path.

rclpy's executor walks every waitable of a node on every wake-up, and by default each publisher
and subscription brings its own QoS-event handlers (incompatible QoS or type, matched) that
only log. With a per-UAV publisher for every rejection topic and one intent per UAV per round,
those walks cost more than the work itself. The mission's QoS are fixed by the nodes on both
ends, so nothing is lost; an outside tool with an incompatible QoS still gets its own warning.
"""
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks

NO_PUB_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
NO_SUB_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)
