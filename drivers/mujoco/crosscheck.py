"""MuJoCo side of tests/mujoco_crosscheck.rs.

    python3 crosscheck.py MODEL.xml CASES.json

CASES.json: {"cases": [{"q": [..], "qd": [..]}, ...]}. Prints one JSON object:
{"mujoco": version, "model_hash": "0x..", "cases": [{"mass": [[..]], "bias": [..]}]},
with MuJoCo's mass matrix (mj_fullM after mj_forward) and bias forces (qfrc_bias =
C(q, qd) qd + g(q)) of each state. The model hash is recomputed from the MJCF's
rtbot_hash_words (rtbot_mjcf.read_info raises if it does not match).
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from rtbot_mjcf import full_mass_matrix, read_info  # noqa: E402


def main() -> int:
    model_path, cases_path = sys.argv[1], sys.argv[2]
    m = mujoco.MjModel.from_xml_path(model_path)
    info = read_info(m)
    d = mujoco.MjData(m)
    cases = json.loads(Path(cases_path).read_text())["cases"]
    out = []
    for c in cases:
        d.qpos[:] = np.array(c["q"], dtype=float)
        d.qvel[:] = np.array(c["qd"], dtype=float)
        d.ctrl[:] = 0.0
        d.qfrc_applied[:] = 0.0
        mujoco.mj_forward(m, d)
        out.append({"mass": full_mass_matrix(m, d).tolist(), "bias": d.qfrc_bias.tolist()})
    print(json.dumps({"mujoco": mujoco.__version__, "model_hash": f"{info.model_hash:#018x}", "cases": out}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
