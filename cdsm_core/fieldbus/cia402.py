"""The CiA 402 power state machine, as a drive runs it (the simulated slaves) and as a master reads
it from the statusword (the backend).

States, statusword bits and controlword commands follow CiA 402 (IEC 61800-7-201): statusword
bit 0 ready to switch on, 1 switched on, 2 operation enabled, 3 fault, 4 voltage enabled,
5 quick stop (0 = active), 6 switch on disabled, 9 remote.  The master decodes with the
``canopen`` library's table (canopen.profiles.p402.State402.SW_MASK); the drive below encodes
from the bit definitions itself, so a test comparing the two checks one against the other.
"""
from __future__ import annotations

from canopen.profiles.p402 import State402

NOT_READY = 'NOT READY TO SWITCH ON'
SWITCH_ON_DISABLED = 'SWITCH ON DISABLED'
READY = 'READY TO SWITCH ON'
SWITCHED_ON = 'SWITCHED ON'
OPERATION_ENABLED = 'OPERATION ENABLED'
QUICK_STOP_ACTIVE = 'QUICK STOP ACTIVE'
FAULT_REACTION_ACTIVE = 'FAULT REACTION ACTIVE'
FAULT = 'FAULT'

# controlword commands the master sends (CiA 402 device control)
CW_DISABLE_VOLTAGE = 0x0000
CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007            # also "disable operation" from operation enabled
CW_ENABLE_OPERATION = 0x000F
CW_QUICK_STOP = 0x0002
CW_FAULT_RESET = 0x0080

MODE_CST = 10                    # 0x6060: cyclic synchronous torque mode

# bits of each state's statusword (before the voltage-enabled and remote bits)
_STATE_BITS = {NOT_READY: 0x0000, SWITCH_ON_DISABLED: 0x0040, READY: 0x0021, SWITCHED_ON: 0x0023,
               OPERATION_ENABLED: 0x0027, QUICK_STOP_ACTIVE: 0x0007, FAULT_REACTION_ACTIVE: 0x000F,
               FAULT: 0x0008}
_VOLTAGE = {READY, SWITCHED_ON, OPERATION_ENABLED, QUICK_STOP_ACTIVE, FAULT_REACTION_ACTIVE}


def state_of(statusword: int) -> str:
    """The 402 state a statusword reports (the canopen library's masks), or 'UNKNOWN'."""
    for state, (mask, value) in State402.SW_MASK.items():
        if statusword & mask == value:
            return state
    return 'UNKNOWN'


def command_of(controlword: int) -> str:
    """The device-control command a controlword carries (CiA 402's coding of bits 0-3, 7)."""
    if controlword & 0x0080:
        return 'fault reset'
    if controlword & 0x0002 == 0:
        return 'disable voltage'
    if controlword & 0x0006 == 0x0002:
        return 'quick stop'
    if controlword & 0x0007 == 0x0006:
        return 'shutdown'
    if controlword & 0x000F == 0x0007:
        return 'switch on'
    return 'enable operation'       # 0x000F


class Drive402:
    """A drive's power state machine: transitions 0-16 of CiA 402, a fault reaction, and an
    interlock input (the wired e-stop chain) that quick-stops the drive and blocks enabling."""

    def __init__(self):
        self.state = SWITCH_ON_DISABLED      # transitions 0-1 are the drive's own, after power-up
        self.interlock_open = False
        self._last_controlword = 0
        self.transitions = []                # (from, to), for tests and logs

    def _go(self, state: str) -> None:
        if state != self.state:
            self.transitions.append((self.state, state))
            self.state = state

    @property
    def statusword(self) -> int:
        word = _STATE_BITS[self.state] | 0x0200          # remote: controlled over the bus
        if self.state in _VOLTAGE:
            word |= 0x0010
        return word

    @property
    def enabled(self) -> bool:
        """Torque follows the target (CST) only in operation enabled."""
        return self.state == OPERATION_ENABLED

    def controlword(self, word: int) -> None:
        """Apply a controlword (CiA 402 transitions 2-12, 15, 16)."""
        rising_reset = bool(word & 0x0080) and not self._last_controlword & 0x0080
        self._last_controlword = word
        command = command_of(word)
        state = self.state
        if state in (FAULT, FAULT_REACTION_ACTIVE):
            if state == FAULT and rising_reset:
                self._go(SWITCH_ON_DISABLED)                         # 15
            return
        if command == 'fault reset':
            return
        if command == 'disable voltage':
            if state != NOT_READY:
                self._go(SWITCH_ON_DISABLED)                         # 7, 9, 10, 12
        elif command == 'quick stop':
            if state == OPERATION_ENABLED:
                self._go(QUICK_STOP_ACTIVE)                          # 11
            elif state in (READY, SWITCHED_ON):
                self._go(SWITCH_ON_DISABLED)                         # 7, 10
        elif command == 'shutdown':
            if state in (SWITCH_ON_DISABLED, SWITCHED_ON, OPERATION_ENABLED):
                self._go(READY)                                      # 2, 6, 8
            elif state == QUICK_STOP_ACTIVE:
                self._go(SWITCH_ON_DISABLED)                         # 12
        elif command == 'switch on':
            if state == READY:
                self._go(SWITCHED_ON)                                # 3
            elif state == OPERATION_ENABLED:
                self._go(SWITCHED_ON)                                # 5
        else:                                                        # enable operation
            if self.interlock_open:
                return                                               # the chain blocks enabling
            if state == SWITCHED_ON:
                self._go(OPERATION_ENABLED)                          # 4
            elif state == QUICK_STOP_ACTIVE:
                self._go(OPERATION_ENABLED)                          # 16 (quick stop option 5-8)

    def fault(self) -> None:
        """A fault the drive detected: fault reaction active, then fault (13, 14)."""
        self._go(FAULT_REACTION_ACTIVE)
        self._go(FAULT)

    def set_interlock(self, open_: bool) -> None:
        """The e-stop chain at the drive's interlock input: opening it quick-stops a running drive."""
        self.interlock_open = bool(open_)
        if self.interlock_open and self.state == OPERATION_ENABLED:
            self._go(QUICK_STOP_ACTIVE)                              # 11, by the drive itself
