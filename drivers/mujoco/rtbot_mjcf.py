"""Load and verify an MJCF model written by `rtbot export mjcf`.

The export stores, in `<custom>`, the robot model's hash (`rtbot_model_hash`), the
contract version, and the 64-bit words that `robot::Model::compute_hash` feeds to
FNV-1a (`rtbot_hash_words`). This module recomputes the hash from the words exactly
like robot/src/model.rs (64-bit FNV-1a over the little-endian bytes of each word;
the words are the joint count, then per joint the placement rotation columns and
position, the limits, mass, centre of mass and inertia columns, then the tool pose and
gravity, as f64 bits with -0.0 written as 0.0), decodes the exact numbers (limits
included, infinite ones too), and checks that the compiled MuJoCo model carries them.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import mujoco
import numpy as np

CONTRACT_VERSION = 2
FNV_OFFSET = 0xCBF29CE484222325
FNV_PRIME = 0x00000100000001B3
WORDS_PER_JOINT = 12 + 5 + 3 + 9
# robot::model::PRISMATIC_TAG: after a prismatic joint's words (the bits of a NaN).
PRISMATIC_TAG = 0x7FF8_7072_6973_6D00


def fnv1a64(words: list[int]) -> int:
    h = FNV_OFFSET
    for w in words:
        for b in w.to_bytes(8, "little"):
            h ^= b
            h = (h * FNV_PRIME) & 0xFFFFFFFFFFFFFFFF
    return h


def f64_word(x: float) -> int:
    """The word compute_hash uses for a number (-0.0 normalised to 0.0)."""
    if x == 0.0:
        x = 0.0
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def word_f64(w: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", w))[0]


def model_hash_from_numbers(placements, limits, masses, coms, inertias, tool, gravity) -> int:
    """compute_hash from numbers: placements/tool as (rot 3x3 row-major, pos 3)."""
    words = [len(placements)]

    def pose(rot, pos):
        rot = np.asarray(rot, dtype=float)
        for c in range(3):  # columns, as glam's x_axis, y_axis, z_axis
            words.extend(f64_word(float(rot[r, c])) for r in range(3))
        words.extend(f64_word(float(v)) for v in pos)

    for (rot, pos), lim, m, com, inertia in zip(placements, limits, masses, coms, inertias):
        pose(rot, pos)
        words.extend(f64_word(float(v)) for v in (*lim, m))
        words.extend(f64_word(float(v)) for v in com)
        inertia = np.asarray(inertia, dtype=float)
        for c in range(3):
            words.extend(f64_word(float(inertia[r, c])) for r in range(3))
    pose(*tool)
    words.extend(f64_word(float(v)) for v in gravity)
    return fnv1a64(words)


def _text(m: mujoco.MjModel, name: str) -> str | None:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        return None
    adr, size = int(m.text_adr[i]), int(m.text_size[i])
    return bytes(m.text_data[adr : adr + size]).split(b"\0", 1)[0].decode()


def _numeric(m: mujoco.MjModel, name: str) -> np.ndarray | None:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        return None
    adr, size = int(m.numeric_adr[i]), int(m.numeric_size[i])
    return np.array(m.numeric_data[adr : adr + size], dtype=float)


class ModelError(Exception):
    """The MJCF is not a model of this contract or does not carry its robot's numbers."""


@dataclass
class RobotInfo:
    model_hash: int
    n: int
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    mass: np.ndarray
    gravity: np.ndarray
    ee_radius: float
    # Scenario settings (None when exported without --scenario).
    scenario: str | None = None
    rate_hz: float | None = None
    substeps: int = 10
    watchdog_periods: int = 20
    torque_rate_limit: float = 100_000.0
    noise_q: float = 0.0
    noise_qd: float = 0.0
    transport_delay_periods: int = 0
    fifo_priority: int = 70
    exit_after_controller_lost_s: float = 0.0
    wall: tuple | None = None
    extra: dict = field(default_factory=dict)


def read_info(m: mujoco.MjModel) -> RobotInfo:
    """Read and verify the rtbot fields of an exported model; raises ModelError."""
    h = _text(m, "rtbot_model_hash")
    if h is None:
        raise ModelError("the MJCF has no rtbot_model_hash: it was not written by `rtbot export mjcf`")
    cv = _numeric(m, "rtbot_contract_version")
    if cv is None or int(cv[0]) != CONTRACT_VERSION:
        raise ModelError(f"the MJCF is for contract version {None if cv is None else int(cv[0])}, this driver speaks {CONTRACT_VERSION}")
    words_text = _text(m, "rtbot_hash_words")
    if words_text is None:
        raise ModelError("the MJCF has no rtbot_hash_words")
    words = [int(w, 16) for w in words_text.split()]
    model_hash = int(h, 16)
    if fnv1a64(words) != model_hash:
        raise ModelError(f"rtbot_hash_words hash to {fnv1a64(words):#018x}, not the stored model hash {model_hash:#018x}")
    n = words[0]
    if not 1 <= n <= 12:
        raise ModelError(f"rtbot_hash_words is for {n} joints; the contract carries 1 to 12")
    # Per joint WORDS_PER_JOINT words, then PRISMATIC_TAG for a prismatic one.
    starts, prismatic, o = [], [], 1
    for _ in range(n):
        starts.append(o)
        o += WORDS_PER_JOINT
        prismatic.append(o < len(words) and words[o] == PRISMATIC_TAG)
        o += prismatic[-1]
    if len(words) != o + 15:
        raise ModelError(f"rtbot_hash_words has {len(words)} words, expected {o + 15} for {n} joints")
    vals = [word_f64(w) for w in words]
    lower, upper, vel, eff, mass = (np.zeros(n) for _ in range(5))
    for i in range(n):
        a = starts[i] + 12
        lower[i], upper[i], vel[i], eff[i], mass[i] = vals[a : a + 5]
    gravity = np.array(vals[-3:])
    if m.njnt != n or m.nv != n or m.nu != n:
        raise ModelError(f"the MJCF has {m.njnt} joints / {m.nv} dofs / {m.nu} motors, its robot has {n}")
    for i in range(n):
        want = mujoco.mjtJoint.mjJNT_SLIDE if prismatic[i] else mujoco.mjtJoint.mjJNT_HINGE
        if m.jnt_type[i] != want:
            raise ModelError(f"joint {i} is of MuJoCo type {int(m.jnt_type[i])}, the robot's is {'slide' if prismatic[i] else 'hinge'}")
    # The compiled model must carry the hashed numbers (catches edits of the XML).
    if not np.allclose(m.body_mass[1:], mass, rtol=1e-12, atol=0):
        raise ModelError(f"body masses {m.body_mass[1:]} differ from the robot's {mass}")
    if not np.allclose(m.opt.gravity, gravity, rtol=0, atol=1e-12):
        raise ModelError(f"gravity {m.opt.gravity} differs from the robot's {gravity}")
    for i in range(n):
        finite = math.isfinite(lower[i]) and math.isfinite(upper[i])
        if bool(m.jnt_limited[i]) != finite or (finite and not np.allclose(m.jnt_range[i], [lower[i], upper[i]], rtol=0, atol=1e-12)):
            raise ModelError(f"joint {i} range {m.jnt_range[i]} differs from the robot's [{lower[i]}, {upper[i]}]")
    r = _numeric(m, "rtbot_ee_radius")
    info = RobotInfo(model_hash, n, lower, upper, vel, eff, mass, gravity, float(r[0]) if r is not None else 0.0)
    sc = _text(m, "rtbot_scenario")
    if sc is not None:
        info.scenario = sc
        info.rate_hz = float(_numeric(m, "rtbot_rate_hz")[0])
        info.substeps = int(_numeric(m, "rtbot_substeps")[0])
        info.watchdog_periods = int(_numeric(m, "rtbot_watchdog_periods")[0])
        info.torque_rate_limit = float(_numeric(m, "rtbot_torque_rate_limit")[0])
        nz = _numeric(m, "rtbot_noise")
        info.noise_q, info.noise_qd = float(nz[0]), float(nz[1])
        info.transport_delay_periods = int(_numeric(m, "rtbot_transport_delay_periods")[0])
        info.fifo_priority = int(_numeric(m, "rtbot_fifo_priority")[0])
        lost = _numeric(m, "rtbot_exit_after_controller_lost_s")
        info.exit_after_controller_lost_s = float(lost[0]) if lost is not None else 0.0
        w = _numeric(m, "rtbot_wall")
        info.wall = (bool(w[0]), float(w[1]), float(w[2]), float(w[3]))
    return info


def full_mass_matrix(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """The dense M(q) after mj_forward (mj_fullM's signature changed in MuJoCo 4)."""
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)  # MuJoCo >= 4: (m, d, dst)
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)  # MuJoCo 3: (m, dst, qM)
    return M
