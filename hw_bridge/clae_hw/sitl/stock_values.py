"""The values of the stock Crazyflie log variables (``clae_hw.stock_toc``) for a software
drone, from what its model knows (state, supervisor, motors, battery).

Units as the firmware logs them: m, m/s, degrees, g (``acc``), deg/s (``gyro``), motor
ratios 0..65535. What a kinematic drone does not have is served as the firmware's value at
rest: gyro and acceleration of a level drone, a full radio link. ``kalman.var*`` decay
from 0.5 to 1e-4 within a second of ``kalman.resetEstimation``, so cflib's
``Swarm.reset_estimators()`` sees a converging estimate.
"""

from __future__ import annotations

import math
from typing import Any

FULL_MOTOR = 65535
HOVER_THRUST = 0.55      # fraction of full thrust that hovers a Crazyflie 2.1 (about 36,000)
ESTIMATE_VARIANCE = 1e-4           # m^2 of a converged position estimate
RESET_VARIANCE, RESET_TAU_S = 0.5, 0.2
VBAT_EMPTY, VBAT_FULL = 3.0, 4.2


def quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """``(qx, qy, qz, qw)`` of roll, pitch, yaw in degrees (ZYX)."""
    r, p, y = (math.radians(a) / 2.0 for a in (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def _variance(model: Any) -> float:
    since = model.clock_ms() / 1000.0 - model.estimator_reset_s
    return ESTIMATE_VARIANCE + RESET_VARIANCE * math.exp(-max(since, 0.0) / RESET_TAU_S)


def stock_log_value(model: Any, name: str) -> float | None:
    """The value of stock log variable ``name`` for ``model`` (a ``HoverModel``), or None
    for a name that is not stock."""
    group, _, var = name.partition(".")
    if group in ("stateEstimate", "stabilizer", "kalman"):
        s = model.state()
        if var in ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw") and \
                group != "kalman":
            return s[var]
        if group == "stateEstimate" and var in ("ax", "ay", "az"):
            return 0.0
        if var in ("qx", "qy", "qz", "qw", "q0", "q1", "q2", "q3"):
            q = quaternion(s["roll"], s["pitch"], s["yaw"])
            return q[{"qx": 0, "qy": 1, "qz": 2, "qw": 3, "q0": 3, "q1": 0, "q2": 1,
                      "q3": 2}[var]]
        if group == "stabilizer" and var == "thrust":
            return _motor(model)
        if group == "kalman" and var.startswith("state"):
            key = {"X": "x", "Y": "y", "Z": "z", "PX": "vx", "PY": "vy", "PZ": "vz"}
            return s.get(key.get(var[5:], ""), 0.0)
        if group == "kalman" and var.startswith("var"):
            return _variance(model)
        return 0.0 if group == "stabilizer" else None
    if group == "acc":
        return model.acc_z if var == "z" else 0.0
    if group == "gyro":
        return 0.0
    if group == "motor":
        return _motor(model)
    if group == "pm":
        vbat = float(model.logs.get("pm.vbat", VBAT_FULL))
        level = min(max((vbat - VBAT_EMPTY) / (VBAT_FULL - VBAT_EMPTY), 0.0), 1.0) * 100.0
        return {"vbat": vbat, "vbatMV": vbat * 1000.0, "batteryLevel": level,
                "temp": 25.0}.get(var, 0.0)
    if group == "radio":
        return {"rssi": 40.0, "isConnected": 1.0}.get(var, 0.0)
    sup = model.supervisor
    if group == "sys":
        return float({"canfly": sup.can_fly, "isFlying": sup.is_flying,
                      "isTumbled": sup.tumbled}.get(var, 0))
    if group == "supervisor":
        return float(model.supervisor_info()) if var == "info" else abs(model.acc_z)
    return None


def _motor(model: Any) -> float:
    return HOVER_THRUST * FULL_MOTOR if model.motors_on else 0.0
