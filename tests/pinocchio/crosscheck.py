"""Pinocchio side of tests/pinocchio_crosscheck.rs.

    python3 crosscheck.py ROBOT.urdf TIP_LINK CASES.json

CASES.json: {"cases": [{"q": [..], "qd": [..], "qdd": [..], "wrench": [6]}, ...]}, joint
order along the chain from the root to TIP_LINK. Loads the URDF with Pinocchio (fixed
base, gravity -9.81 along z), locks every joint that is not on the root-to-tip chain
(at zero, or at the middle of its limits when zero is outside them: the rule of
robot::spec::urdf) with buildReducedModel, and prints one JSON object:
{"pinocchio": version, "joints": [names], "cases": [{"fk", "jacobian", "jdot_qd", "mass",
"coriolis", "gravity", "tau"}]}, where jacobian is the tip frame's LOCAL_WORLD_ALIGNED
Jacobian, jdot_qd its classical acceleration at qdd = 0, coriolis = C(q, qd) qd
(nonLinearEffects - computeGeneralizedGravity) and tau = RNEA with the wrench the tip
exerts on the environment (applied to the robot as -wrench at the tip origin, through
Pinocchio's external forces in the joint frame).
"""

import json
import sys

import numpy as np
import pinocchio as pin


def chain_joints(model: pin.Model, frame_id: int) -> set[int]:
    j = model.frames[frame_id].parentJoint
    out = set()
    while j != 0:
        out.add(j)
        j = model.parents[j]
    return out


def lock_config(model: pin.Model) -> np.ndarray:
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq != 1:
            continue  # continuous joints (cos, sin): neutral is angle zero
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        q[jm.idx_q] = 0.0 if lo <= 0.0 <= hi else 0.5 * (lo + hi)
    return q


def to_pin_q(model: pin.Model, q: list[float]) -> np.ndarray:
    out = []
    for k, jm in enumerate(model.joints[1:]):
        if jm.nq == 2:
            out += [np.cos(q[k]), np.sin(q[k])]
        else:
            out.append(q[k])
    return np.array(out)


def main() -> int:
    urdf, tip, cases_path = sys.argv[1], sys.argv[2], sys.argv[3]
    full = pin.buildModelFromUrdf(urdf)
    keep = chain_joints(full, full.getFrameId(tip))
    lock = [j for j in range(1, full.njoints) if j not in keep]
    model = pin.buildReducedModel(full, lock, lock_config(full)) if lock else full
    data = model.createData()
    fid = model.getFrameId(tip)
    jid = model.frames[fid].parentJoint
    out = []
    for c in json.loads(open(cases_path).read())["cases"]:
        q = to_pin_q(model, c["q"])
        v, a, w = np.array(c["qd"]), np.array(c["qdd"]), np.array(c["wrench"])
        pin.forwardKinematics(model, data, q, v, 0 * a)
        pin.updateFramePlacements(model, data)
        fk = data.oMf[fid].homogeneous.copy()
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        cqd = pin.nonLinearEffects(model, data, q, v) - g
        # The environment pushes on the robot with -w at the tip origin (world axes).
        f_tip = pin.Force(-w[:3], -w[3:])
        f_world = pin.SE3(np.eye(3), fk[:3, 3]).act(f_tip)
        pin.forwardKinematics(model, data, q)
        fext = pin.StdVec_Force()
        for j in range(model.njoints):
            fext.append(data.oMi[j].actInv(f_world) if j == jid else pin.Force.Zero())
        tau = pin.rnea(model, data, q, v, a, fext)
        out.append({
            "fk": fk.tolist(),
            "jacobian": jac.tolist(),
            "jdot_qd": list(acc.linear) + list(acc.angular),
            "mass": m.tolist(),
            "coriolis": cqd.tolist(),
            "gravity": g.tolist(),
            "tau": tau.tolist(),
        })
    names = [model.names[j] for j in range(1, model.njoints)]
    print(json.dumps({"pinocchio": pin.__version__, "joints": names, "cases": out}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
