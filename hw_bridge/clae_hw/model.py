"""What a software Crazyflie asks of the world it flies in: the ``DroneModel`` interface.

The CRTP server knows nothing about physics. It calls a model for

- ``clock_ms()``: the drone's monotonic clock in ms (log timestamps; 24 bits are sent);
- ``log_value(name)``: the current value of a log variable, ``"stateEstimate.x"``;
- ``get_param(name)`` / ``set_param(name, value)``: a param by full name (values arrive
  already decoded in the param's declared type; read-only params are never set);
- ``on_command(command)``: a decoded setpoint, high-level command or arming request
  (``clae_hw.commands``);
- ``on_appchannel(data)``: an appchannel packet (port 13 channel 2, up to 30 bytes).

Sending the other way (appchannel, console) is the server's job:
``SoftCrazyflie.send_appchannel(data)``; whoever builds a model that talks back hands it the
server's method.

Every call comes from the server's reactor thread (one thread serves all drones of a
``SoftSwarm``), so a model must answer quickly (microseconds: 8 drones with two 100 Hz
blocks make ~1600 ``log_value`` batches a second) and must guard its state if it has threads
of its own. Names the model does not know: ``log_value`` may return 0, ``get_param`` may
raise ``KeyError`` (the server then serves 0).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from clae_hw.commands import Command


@runtime_checkable
class DroneModel(Protocol):
    """The world of one software Crazyflie, as its CRTP server sees it."""

    def clock_ms(self) -> int:
        """Milliseconds of a monotonic clock (the firmware's tick count)."""
        ...

    def log_value(self, name: str) -> float:
        """The current value of log variable ``group.name``."""
        ...

    def get_param(self, name: str) -> float:
        """The current value of param ``group.name``."""
        ...

    def set_param(self, name: str, value: float) -> None:
        """Set param ``group.name`` (already converted to its type)."""
        ...

    def on_command(self, command: Command) -> None:
        """A setpoint, high-level command or supervisor request arrived."""
        ...

    def on_appchannel(self, data: bytes) -> None:
        """An appchannel packet arrived."""
        ...
