"""The stock Crazyflie 2.1 log and param groups a ground station uses, as the firmware
declares them (crazyflie-firmware 2a18fc29: ``stabilizer.c``, ``supervisor.c``,
``estimator_kalman.c``, ``pm_stm32f4.c``, ``motors.c``, ``radiolink.c``, ``system.c``,
``version.vtpl`` and the deck drivers): real names and types, in that order, followed by the
software Crazyflie's own ``sitl`` group.

A software Crazyflie serves these before the CLAE app's own groups, so plain cflib code
written for a real drone (``SyncLogger`` on ``stabilizer.roll``,
``Swarm.reset_estimators()``, ``stabilizer.estimator``) runs against ``clae hw sim``
unchanged. ``clae_hw.sitl.stock_values`` gives their values. Not at that commit (so not
served): ``system.forceArm``.
"""

from __future__ import annotations

from clae_hw.toc import LOG_TYPE_NAMES, PARAM_EXTENDED, PARAM_RONLY, PARAM_TYPE_NAMES, TocEntry

_LOG = {"u8": LOG_TYPE_NAMES["LOG_UINT8"], "u16": LOG_TYPE_NAMES["LOG_UINT16"],
        "u32": LOG_TYPE_NAMES["LOG_UINT32"], "i8": LOG_TYPE_NAMES["LOG_INT8"],
        "i16": LOG_TYPE_NAMES["LOG_INT16"], "i32": LOG_TYPE_NAMES["LOG_INT32"],
        "f": LOG_TYPE_NAMES["LOG_FLOAT"]}
_PARAM = {"u8": PARAM_TYPE_NAMES["PARAM_UINT8"], "u16": PARAM_TYPE_NAMES["PARAM_UINT16"],
          "u32": PARAM_TYPE_NAMES["PARAM_UINT32"], "i8": PARAM_TYPE_NAMES["PARAM_INT8"],
          "f": PARAM_TYPE_NAMES["PARAM_FLOAT"]}
_FLAGS = {"": 0, "ro": PARAM_RONLY, "persist": PARAM_EXTENDED}

#: group -> "name:type" of the stock log variables
_LOG_GROUPS = {
    "stabilizer": "roll:f pitch:f yaw:f thrust:f intToOut:u32",
    "acc": "x:f y:f z:f",
    "gyro": "x:f y:f z:f xRaw:i16 yRaw:i16 zRaw:i16",
    "stateEstimate": "x:f y:f z:f vx:f vy:f vz:f ax:f ay:f az:f roll:f pitch:f yaw:f "
                     "qx:f qy:f qz:f qw:f",
    "motor": "m1:u16 m2:u16 m3:u16 m4:u16 m1req:i32 m2req:i32 m3req:i32 m4req:i32",
    "kalman": "stateX:f stateY:f stateZ:f statePX:f statePY:f statePZ:f "
              "varX:f varY:f varZ:f varPX:f varPY:f varPZ:f q0:f q1:f q2:f q3:f",
    "pm": "vbat:f vbatMV:u16 chargeCurrent:f state:i8 batteryLevel:u8 temp:f",
    "radio": "rssi:u8 isConnected:u8 numRxBc:u16 numRxUc:u16",
    "sys": "canfly:u8 isFlying:u8 isTumbled:u8",
    "supervisor": "info:u16 accNorm:f",
    # the software Crazyflie's own: how far its clock is behind wall time (ms)
    "sitl": "lagMs:u32",
}

#: group -> "name:type[:flag]=default" of the stock params
_PARAM_GROUPS = {
    "commander": "enHighLevel:u8=0",
    "stabilizer": "estimator:u8=2 controller:u8=0 stop:u8=0",
    "kalman": "resetEstimation:u8=0 maxPos:f=100 maxVel:f=10 initialX:f=0 initialY:f=0 "
              "initialZ:f=0 initialYaw:f=0",
    "supervisor": "infdmp:u8=0 prefltTimeout:u16:persist=30000 "
                  "landedTimeout:u16:persist=3000 tmblChckEn:u8:persist=1 "
                  "spinupTimeout:u16:persist=2000 crashDetectGs:f:persist=0",
    "motorPowerSet": "enable:u8=0 m1:u16=0 m2:u16=0 m3:u16=0 m4:u16=0",
    "system": "selftestPassed:i8:ro=1 assertInfo:u8=0 taskDump:u8=0",
    "pm": "lowVoltage:f:persist=3.2 criticalLowVoltage:f:persist=3.0",
    "deck": "bcFlow2:u8:ro=1 bcZRanger2:u8:ro=0 bcMultiranger:u8:ro=0 bcLighthouse4:u8:ro=0 "
            "bcLoco:u8:ro=0 bcAI:u8:ro=0 bcUSD:u8:ro=0 bcLedRing:u8:ro=0",
    "firmware": "revision0:u32:ro=0 revision1:u16:ro=0 modified:u8:ro=0",
    "cpu": "flash:u16:ro=1024 id0:u32:ro=0 id1:u32:ro=0 id2:u32:ro=0",
}


def _logs() -> tuple[TocEntry, ...]:
    return tuple(TocEntry(group, name, _LOG[kind])
                 for group, names in _LOG_GROUPS.items()
                 for name, kind in (item.split(":") for item in names.split()))


def _params() -> tuple[TocEntry, ...]:
    entries = []
    for group, items in _PARAM_GROUPS.items():
        for item in items.split():
            spec, default = item.split("=")
            name, kind, *flag = spec.split(":")
            entries.append(TocEntry(group, name, _PARAM[kind] | _FLAGS[flag[0] if flag else ""],
                                    float(default)))
    return tuple(entries)


#: stock log variables, then the ``sitl`` group
STANDARD_LOGS: tuple[TocEntry, ...] = _logs()
#: stock params
STANDARD_PARAMS: tuple[TocEntry, ...] = _params()
