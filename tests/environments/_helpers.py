"""Test helpers: numerical inverse kinematics on the analytic forward kinematics."""

import numpy as np
from scipy.optimize import minimize


def ik(robot, arm, target, q0=None):
    """Joint angles of ``arm`` (0 left, 1 right) putting its end-effector at ``target`` (within limits)."""
    sl = robot.world.arm_slices[arm]
    full = robot.joint_angles().copy()
    lo, hi = robot.joint_mins[sl], robot.joint_maxs[sl]
    ee = robot.arm_sip_slices[arm].start
    if q0 is None:
        q0 = full[sl]

    def cost(q):
        full[sl] = q
        return float(np.sum((robot.forward_kinematics(full)[ee] - target) ** 2))

    best = None
    for start in (q0, (lo + hi) / 2):
        res = minimize(cost, np.clip(start, lo, hi), bounds=list(zip(lo, hi)))
        if best is None or res.fun < best.fun:
            best = res
    return best.x


def place_hand(robot, arm, target):
    """Teleport ``arm`` so its end-effector is at ``target``; returns the full joint vector."""
    q = robot.joint_angles().copy()
    sl = robot.world.arm_slices[arm]
    q[sl] = ik(robot, arm, target)
    robot.set_joint_angles(q)
    return q
