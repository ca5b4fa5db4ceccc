"""A small lifecycle manager of the emulator: its state, transitions, reset and takes.

What a HIL rig does between two test cases, through the emulator's services
(``eha_managed_node``, docs/node.md "Lifecycle"): ``<emulator>/get_state`` and
``<emulator>/change_state`` (lifecycle_msgs), ``<emulator>/reset``, ``start_take`` and
``stop_take`` (std_srvs/Trigger), and the parameter ``take_name``. ``eha_scenario
--managed`` drives a case with it: :meth:`EmulatorRig.bring_up` before playing,
:meth:`EmulatorRig.wind_down` after.
"""

import time
from typing import Optional

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import Trigger

__all__ = ['EmulatorRig', 'RigError']


class RigError(RuntimeError):
    """A service of the emulator did not answer, or refused; the message says which."""


class EmulatorRig:
    """The calls of a lifecycle manager on the node ``emulator`` (in the caller's namespace).

    Each call spins ``node`` until answered, at most ``timeout_s`` [s].
    """

    def __init__(self, node, emulator: str = 'eha', timeout_s: float = 10.0) -> None:
        """Create the clients (answers are awaited on ``node``)."""
        self._node, self._emulator, self._timeout_s = node, emulator, timeout_s
        self._get_state = node.create_client(GetState, f'{emulator}/get_state')
        self._change_state = node.create_client(ChangeState, f'{emulator}/change_state')
        self._triggers = {name: node.create_client(Trigger, f'{emulator}/{name}')
                          for name in ('reset', 'start_take', 'stop_take')}
        self._parameters = AsyncParameterClient(node, emulator)
        self._answering = False

    def _wait(self, future, what):
        rclpy.spin_until_future_complete(self._node, future, timeout_sec=self._timeout_s)
        if not future.done():
            raise RigError(f'{self._emulator}: no answer to {what} within {self._timeout_s:g} s')
        return future.result()

    def _call(self, client, request, what):
        self._wait_until_answering()
        if not client.wait_for_service(timeout_sec=self._timeout_s):
            raise RigError(f'{client.srv_name}: no such service within {self._timeout_s:g} s '
                           '(is the emulator eha_managed_node?)')
        return self._wait(client.call_async(request), what)

    def _wait_until_answering(self):
        """Ask the state until answered: the emulator then knows this node's clients.

        A service may answer a client it has not discovered yet into the void; the clients
        are made together, so once ``get_state`` answers, the emulator knows the others.
        """
        if self._answering:
            return
        deadline = time.monotonic() + self._timeout_s
        while not self._get_state.wait_for_service(timeout_sec=0.1):
            if time.monotonic() >= deadline:
                raise RigError(f'{self._get_state.srv_name}: no such service within '
                               f'{self._timeout_s:g} s (is the emulator eha_managed_node?)')
        while True:
            future = self._get_state.call_async(GetState.Request())
            rclpy.spin_until_future_complete(self._node, future, timeout_sec=1.0)
            if future.done():
                break
            if time.monotonic() >= deadline:
                raise RigError(f'{self._emulator}: get_state unanswered within '
                               f'{self._timeout_s:g} s')
        self._answering = True

    def state(self) -> str:
        """Return the emulator's lifecycle state: unconfigured, inactive, active..."""
        return self._call(self._get_state, GetState.Request(), 'get_state').current_state.label

    def transition(self, label: str) -> None:
        """Make transition ``label`` (configure, activate, deactivate, cleanup, shutdown).

        :raises RigError: if refused, naming the state the emulator is in.
        """
        request = ChangeState.Request(transition=Transition(label=label))
        if not self._call(self._change_state, request, label).success:
            raise RigError(f'{self._emulator}: {label} refused (state {self.state()}; the '
                           "emulator's log says why)")

    def trigger(self, name: str) -> str:
        """Call the Trigger service ``name`` (reset, start_take, stop_take); return its answer.

        :raises RigError: if refused, with the emulator's reason.
        """
        response = self._call(self._triggers[name], Trigger.Request(), name)
        if not response.success:
            raise RigError(f'{self._emulator}/{name}: {response.message}')
        return response.message

    def set_take_name(self, name: str) -> None:
        """Name the next take (the parameter ``take_name``)."""
        if not self._parameters.wait_for_services(timeout_sec=self._timeout_s):
            raise RigError(f'{self._emulator}: no parameter services')
        result = self._wait(self._parameters.set_parameters(
            [Parameter('take_name', value=name)]), 'set_parameters').results[0]
        if not result.successful:
            raise RigError(f'{self._emulator}: take_name {name!r} refused: {result.reason}')

    def bring_up(self, reset: bool = False, take: Optional[str] = None) -> str:
        """Make the emulator ready for a case and active; return what was done.

        Configured if unconfigured, deactivated if active; then reset (``reset``) or a
        take begun (``take``: its name; a take begins with a reset); then activated.
        """
        done = []
        state = self.state()
        if state == 'unconfigured':
            self.transition('configure')
            done.append('configured')
        elif state == 'active':
            self.transition('deactivate')
            done.append('deactivated')
        elif state != 'inactive':
            raise RigError(f'{self._emulator}: in state {state}, cannot be brought up')
        if take is not None:
            self.set_take_name(take)
            done.append(self.trigger('start_take'))
        elif reset:
            done.append(self.trigger('reset'))
        self.transition('activate')
        done.append('activated')
        return '; '.join(done)

    def wind_down(self, take: bool = False) -> str:
        """Deactivate the emulator and end the take (``take``); return what was done."""
        self.transition('deactivate')
        done = ['deactivated']
        if take:
            done.append(self.trigger('stop_take'))
        return '; '.join(done)
