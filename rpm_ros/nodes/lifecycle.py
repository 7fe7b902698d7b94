"""
Managed (lifecycle) nodes, as Nav2's lifecycle manager drives its servers.

Each rpm_ros node is an rclpy ``LifecycleNode``. Its parameters are declared
and checked when it is built (a bad one is an error at start-up, exit 2);
``configure`` sets up what it maps with, ``activate`` subscribes and starts
its timers (so it takes input and publishes), ``deactivate`` unsubscribes
and stops them (the map and state stay), ``cleanup`` forgets the state, and
``shutdown`` runs the node's last work (the occupancy node saves its map).
With ``autostart`` (default true, as the lifecycle manager's own) a node
configures and activates itself at start, so ``rpm-ros run`` and the launch
file need nothing more; with ``autostart: false`` it waits, unconfigured,
for ``~/change_state``.
"""

from __future__ import annotations

import sys

from rclpy._rclpy_pybind11 import RCLError
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rpm_ros.errors import RpmError


SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class ManagedNode(LifecycleNode):
    """
    A lifecycle node whose subscriptions and timers exist only while it is active.

    Subclasses register what activation creates with :meth:`while_active`, and may override
    :meth:`configure`, :meth:`cleanup` and :meth:`stop`; they call :meth:`autostart` last in
    their constructor.
    """

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        from rpm_ros.node_config import LIFECYCLE
        from rpm_ros.nodes.parameters import _descriptor
        from rpm_ros.nodes.qos import without_publisher_events

        without_publisher_events(self)  # as qos.publisher makes the node's own

        for key, (default, text) in LIFECYCLE.items():
            self.declare_parameter(key, default, _descriptor(text))
        answer = self._service_change_state.callback

        def change_state(request, response):  # rclpy raises for a transition the state lacks
            try:
                return answer(request, response)
            except RCLError as exc:
                self.get_logger().warning(f'~/change_state refused: {exc}')
                response.success = False
                return response

        self._service_change_state.callback = change_state
        self._activators: list = []  # callables creating a subscription, timer or list of them
        self._active: list = []
        self._stopped = False
        self._failure = ''

    def while_active(self, create) -> None:
        """Call ``create()`` on each activation; destroy what it returns on deactivation."""
        self._activators.append(create)

    def autostart(self) -> None:
        """Configure and activate now where ``autostart``; raise :class:`RpmError` on failure."""
        if not self.get_parameter('autostart').value:
            self.get_logger().info(
                'unconfigured: waiting for ~/change_state (configure, activate)'
            )
            return
        for name, trigger in (
            ('configure', self.trigger_configure),
            ('activate', self.trigger_activate),
        ):
            if trigger() != SUCCESS:
                raise RpmError(
                    f'{self.get_fully_qualified_name()}: {name} failed: '
                    f'{self._failure or "see the log above"}'
                )

    @property
    def lifecycle_state(self) -> str:
        """Return the current state's label: unconfigured, inactive, active or finalized."""
        return self._state_machine.current_state[1]

    # --- what subclasses may override ----------------------------------------
    def configure(self) -> None:
        """Set up what the node maps with; raise :class:`RpmError` to refuse."""

    def cleanup(self) -> None:
        """Forget what the node has mapped (back to unconfigured)."""

    def stop(self) -> None:
        """Run the node's last work (once, at shutdown)."""

    # --- transitions ---------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.configure()
        except Exception as exc:  # rclpy would swallow it: say it
            self._failure = (
                str(exc) if isinstance(exc, RpmError) else f'{type(exc).__name__}: {exc}'
            )
            self.get_logger().error(f'configure failed: {exc}')
            return FAILURE
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            for create in self._activators:
                made = create()
                self._active.extend(made if isinstance(made, (list, tuple)) else [made])
        except Exception as exc:  # rclpy would swallow it: say it, and leave nothing half made
            self._failure = f'{type(exc).__name__}: {exc}'
            self.get_logger().error(f'activate failed: {self._failure}')
            self._deactivate()
            return FAILURE
        return super().on_activate(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate()
        return super().on_error(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate()
        self.shutdown()
        return super().on_shutdown(state)

    def shutdown(self) -> None:
        """Run :meth:`stop` once: on the shutdown transition, or on Ctrl-C / SIGTERM."""
        if self._stopped:
            return
        self._stopped = True
        self.stop()

    def _deactivate(self) -> None:
        from rclpy.subscription import Subscription
        from rclpy.timer import Timer

        for entity in self._active:
            if isinstance(entity, Subscription):
                self.destroy_subscription(entity)
            elif isinstance(entity, Timer):
                self.destroy_timer(entity)
        self._active = []

    def say(self, line: str) -> None:
        """Log ``line``, or print it to stderr where the context is gone (after Ctrl-C)."""
        if self.context.ok():
            self.get_logger().info(line)
        else:
            print(f'[{self.get_fully_qualified_name()}] {line}', file=sys.stderr)
