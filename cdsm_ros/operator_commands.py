"""The operator's e-stop and reset at the hardware node: one latch, three ways in.

* the local control socket (cdsm_core/runtime/local_control.py: ``cdsm estop`` / ``cdsm
  reset`` on this machine, no DDS discovery), polled without blocking at the start of every
  tick (every 50 ms before the drives' cycle runs): a request acts on that tick's decision
  and is answered after the tick with the drives' state;
* ~/estop and ~/reset (std_srvs/Trigger), for remote callers;
* the backend's hardware e-stop (its ``estop_input()``, read by the drives' cycle every tick,
  cdsm_core/runtime/drive_cycle.py): while it gives a reason the drives stay in ``estop``
  and a reset is refused.

A reset only ever goes to ``waiting``: the drives hold until a fresh motor command.
"""
from __future__ import annotations

from std_srvs.srv import Trigger

from cdsm_core.runtime.local_control import LocalControlServer


class OperatorCommands:
    """``estop``, ``reset`` and ``state`` for a hardware node (``node.cycle``, ``node.backend``)."""

    def __init__(self, node):
        self.node = node
        # LocalControlError (the socket's name is taken) is the node's to report
        self.local = LocalControlServer(node.get_fully_qualified_name(), node.context.get_domain_id())
        self.answers = []           # local-control requests acted on, answered after the tick

    def create_services(self) -> None:
        """~/estop and ~/reset (configure: the managed node's entities)."""
        self.node.create_service(Trigger, '~/estop', lambda request, response: self.service('estop', response))
        self.node.create_service(Trigger, '~/reset', lambda request, response: self.service('reset', response))

    def state(self) -> str:
        node = self.node
        if node.supervisor is not None:
            return node.supervisor.state
        return 'configured' if node.backend is not None else 'unconfigured'

    def command(self, command: str, who: str) -> tuple[str, str, str]:
        """``estop``, ``reset`` or ``state`` from ``who`` (the ROS service, a local peer):
        (result 'ok' / 'refused', the drives' state after it, text) -- the local-control
        reply's fields (cdsm_core/runtime/local_control.py), the services' too."""
        node = self.node
        sup = node.supervisor
        if sup is None:
            state = self.state()
            if command == 'state':
                return 'ok', state, f'drives {state}: not started'
            return 'refused', state, ('the drives are not active (nothing to stop)' if command == 'estop'
                                      else 'the drives are not active')
        if command == 'estop':
            node.cycle.estop(who)
            return 'ok', sup.state, f'drives {sup.state} (quick stop and hold)'
        if command == 'reset':
            ok, message = node.cycle.reset()      # refused while the wired chain is open
            if not ok:
                node.get_logger().warning(message)
            return ('ok' if ok else 'refused'), sup.state, f'drives {sup.state}: {message}'
        return 'ok', sup.state, f'drives {sup.state}: {sup.reason}'

    def service(self, command: str, response):
        result, _, text = self.command(command, f'{command} service' if command == 'reset' else 'e-stop service')
        response.success, response.message = result == 'ok', text
        return response

    def poll(self) -> None:
        """The local control socket, polled without blocking (one accept: a few us): each
        request acts now; it is answered by :meth:`answer` after the tick."""
        for request in self.local.poll():
            self.answers.append((request, self.command(request.command, f'local control, {request.who}')))

    def answer(self) -> None:
        """Answer the requests acted on, with the drives' state now (after the tick held)."""
        answers, self.answers = self.answers, []
        for request, (result, _, text) in answers:
            request.answer(result, self.state(), text)

    def values(self) -> dict:
        """For /diagnostics."""
        return {'local_control': '@' + self.local.name, 'local_requests': self.local.served,
                'local_refused_peers': self.local.refused}

    def close(self) -> None:
        self.local.close()
