"""The managed (lifecycle) node shape of the hardware node and both controllers.

After ros2_controllers' one controller life cycle and ros2_control's hardware components:

    unconfigured --configure--> inactive --activate--> active
         ^                        |  ^                    |
         +--------cleanup---------+  +----deactivate------+
    (any of them) --shutdown--> finalized

* construction declares the parameters (from the node's schema, cdsm_core/node_parameters.py)
  and nothing else: a bad parameter file fails here, before anything is built;
* ``configure`` loads the models and configs and creates the node's topics and services
  (the subclass's :meth:`configure`); a ConfigError fails the transition, naming file and
  field, and leaves the node unconfigured;
* ``activate`` starts it (the drives start their cycle, a law starts computing:
  :meth:`activate`); ``deactivate`` stops it (:meth:`deactivate`: the drives go to the
  quick-stop hold, explicitly and not as a trip; a law stops sending);
* ``cleanup`` and ``shutdown`` release what configure made (:meth:`cleanup`, then every
  publisher, subscription, service and timer configure created is destroyed).

Parameters change at run time by their schema's ``changes`` (cdsm_core/config.py):

* ``gains.<name>``: the active law's live gains (its ``Settings`` fields marked ``live``;
  defaults from controllers.yaml), declared at configure.  ``ros2 param set`` / ``cdsm param
  set`` validates the new value with the rest of the law's section (arrays too: their length,
  sign and range) and it takes effect from the next sample; a refused value says why and
  changes nothing; every accepted set goes out on ``~/gains`` (reliable, transient local:
  the bag records it);
* ``inactive`` settings (the drives' safety settings) are refused while the node is active;
  while it is not, the node takes them all or refuses them with the reason (:meth:`take_safety`:
  the hardware node checks them against the robot config and hands the limits to its
  backend), changing nothing when refused;
* everything else is read once (read-only; rclpy refuses a set).

Transitions come over the standard lifecycle_msgs services (``~/change_state``,
``~/get_state``, ...): the bring-up (cdsm_ros/bringup_monitor.py) drives them as a lifecycle manager
does, ``cdsm lifecycle`` by hand.  With ``autostart`` (the default) a node configures and
activates itself at start, so ``ros2 run`` of the nodes one by one still runs the arm.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from cdsm_core.config import ConfigError, key_of, settings
from cdsm_core.io import topics
from cdsm_core.node_parameters import explain

from .messages import StatePublisher
from .parameters import ParameterError, declare_parameters
from .realtime import mark_warm


class ManagedNode(LifecycleNode):
    """Subclasses set ``Parameters`` (their schema) and implement configure / activate /
    deactivate / cleanup; ``self.p`` holds the declared parameters, ``self.active`` whether
    the node is active."""

    Parameters: type

    def __init__(self, name: str):
        super().__init__(name)
        self.p = declare_parameters(self, self.Parameters)
        self.active = False
        self.configured = False
        self.transition_error: Exception | None = None   # why the last transition failed
        self._made: list = []
        self.gains_law = None             # a controller node's law (its gains are parameters)
        self.gains_pub = None
        self._declaring = False
        self._inactive_only = {f.name for f, s in settings(self.Parameters) if s.changes == 'inactive'}
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------ run-time parameters
    def declare_gains(self, law) -> None:
        """The law's live gains as parameters ``gains.<key>`` (at configure), and ~/gains."""
        from rcl_interfaces.msg import ParameterDescriptor
        self.gains_law = law
        specs = {key_of(f, s): s for f, s in settings(law.Settings)}
        self.gains_pub = StatePublisher(self, topics.GAINS, 'trajectory')
        self._declaring = True
        try:
            for key, value in law.live_gains().items():
                name = f'gains.{key}'
                spec = specs[key]
                value = np.asarray(value, float).tolist() if isinstance(value, np.ndarray) else float(value)
                if self.has_parameter(name):     # configured again: the values set before stay
                    law.retune({key: self.get_parameter(name).value})
                    continue
                self.declare_parameter(name, value, ParameterDescriptor(
                    description=f'{explain(spec)} (live: takes effect from the next sample)'))
        finally:
            self._declaring = False
        self.publish_gains()

    def publish_gains(self) -> None:
        if self.gains_pub is not None and self.gains_law is not None:
            self.gains_pub.publish(time.time_ns(), self.gains_law.live_gains())

    def _on_set_parameters(self, parameters):
        from rcl_interfaces.msg import SetParametersResult
        gains = {p.name[len('gains.'):]: p.value for p in parameters if p.name.startswith('gains.')}
        safety = [p.name for p in parameters if p.name in self._inactive_only]
        if safety and self.active:
            return SetParametersResult(successful=False, reason=(
                f'{", ".join(safety)}: a safety setting changes only while the node is inactive '
                f'(cdsm lifecycle {self.get_name()} deactivate)'))
        if safety:                      # all of them taken, or none (the reason said)
            refused = self.take_safety(dataclasses.replace(self.p, **{p.name: p.value for p in parameters
                                                                      if p.name in self._inactive_only}))
            if refused is not None:
                self.get_logger().warning(f'safety setting refused: {refused}')
                return SetParametersResult(successful=False, reason=refused)
        if gains and not self._declaring:
            if self.gains_law is None:
                return SetParametersResult(successful=False, reason='no law configured yet')
            try:
                self.gains_law.retune(gains)
            except ConfigError as exc:
                return SetParametersResult(successful=False, reason=f'{exc.field}: {exc.message}')
            self.get_logger().info(f'gains changed: {", ".join(f"{k} = {v}" for k, v in gains.items())} '
                                   '(from the next sample)')
            self.publish_gains()
        return SetParametersResult(successful=True)

    def take_safety(self, settings) -> str | None:
        """Take ``settings`` (``self.p`` with the ``inactive`` settings changed) while not active:
        all of them (``self.p = settings``) and None, or none and the reason they are refused."""
        self.p = settings
        return None

    # ------------------------------------------------------------------ what subclasses do
    def configure(self) -> None:
        """Load models and configs, create topics and services."""

    def activate(self) -> None:
        """Start: the drives' cycle, or the law."""

    def deactivate(self) -> None:
        """Stop: the drives hold, or the law stops sending."""

    def cleanup(self) -> None:
        """Release what configure loaded (the drives off)."""

    # ------------------------------------------------------------------ the transitions
    def _entities(self) -> set:
        return {*self.publishers, *self.subscriptions, *self.services, *self.timers, *self.clients}

    def _fail(self, what: str, exc: Exception) -> TransitionCallbackReturn:
        self.transition_error = exc
        self.get_logger().error(f'{what} failed: {exc}')
        return TransitionCallbackReturn.FAILURE

    def on_configure(self, state) -> TransitionCallbackReturn:
        before = self._entities()
        try:
            self.configure()
        except (ParameterError, ConfigError, ValueError, OSError) as exc:
            self._made = [e for e in self._entities() if e not in before]
            self._destroy_made()
            return self._fail('configure', exc)
        self._made = [e for e in self._entities() if e not in before]
        self.configured = True
        self.transition_error = None
        mark_warm(self)               # the kernels configure compiled are the warm-up
        self.get_logger().info('configured (inactive)')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        try:
            self.activate()
        except (ParameterError, ConfigError, ValueError, OSError, RuntimeError) as exc:
            return self._fail('activate', exc)
        self.active = True
        mark_warm(self)               # what activate compiled (the plant backend's kernels) too
        self.get_logger().info('active')
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.active = False
        self.deactivate()
        self.get_logger().info('deactivated (inactive)')
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._release()
        self.get_logger().info('cleaned up (unconfigured)')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        if self.active:
            self.active = False
            self.deactivate()
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        self.active = False
        self._release()
        return TransitionCallbackReturn.SUCCESS      # back to unconfigured

    def _release(self) -> None:
        if self.configured:
            self.configured = False
            self.cleanup()
        self._destroy_made()

    def _destroy_made(self) -> None:
        for entity in self._made:
            for destroy in (self.destroy_publisher, self.destroy_subscription, self.destroy_service,
                            self.destroy_timer, self.destroy_client):
                try:
                    if destroy(entity):
                        break
                except Exception:           # noqa: BLE001 -- not of this kind: try the next
                    continue
        self._made = []

    def start(self) -> None:
        """``autostart``: configure and activate now; a failure is fatal (ParameterError)."""
        for name, trigger in (('configure', self.trigger_configure), ('activate', self.trigger_activate)):
            trigger()
            if self.transition_error is not None:
                raise ParameterError(f'{self.get_fully_qualified_name()}: {name}: {self.transition_error}')

    def destroy_node(self):
        """Drives off / law stopped before the node goes, whatever its state."""
        if self.active:
            self.active = False
            self.deactivate()
        if self.configured:
            self.configured = False
            self.cleanup()
        return super().destroy_node()
