"""The ground-station bridge: what an operator runs against a Crazyflie swarm (real radio
URIs or the software swarm's UDP URIs). One concept per module:

``swarmfile`` (the TOML swarm file), ``bundle`` (weights hash and steering layout of a
bundle), ``names`` (param / log names from the firmware app source), ``link``
(connections: cflib ``Swarm`` + ``CachedCfFactory``), ``watchdog`` (timeouts), ``params``
(confirmed param I/O), ``logs`` and ``state`` (log blocks and the latest data),
``uploads`` (obstacles and cameras), ``deploy``, ``commands`` (arming, take-off, landing,
stop), ``safety`` (the policy), ``flight`` (``clae hw fly``), ``stop``, ``telemetry``
(zenoh through the SDK's publisher), ``flash`` (cflib's bootloader), ``scan``.
"""
