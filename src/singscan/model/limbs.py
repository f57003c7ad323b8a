"""End effectors and limbs of a kinematic tree, found from a ``pinocchio.Model`` alone.

A *moving joint* is a 1-DOF joint (the joints singscan can sweep); a floating
base and other multi-DOF joints are held fixed.  The moving joints form a tree
rooted at the world (or at the held base).  A *tip* is a moving joint with no
moving joint below it: a foot, a finger, a gripper jaw, a sensor pan.

Each tip's branch (the moving joints from the root to it, and the frames
rigidly attached to them) is first cut before its first finger or jaw joint
(joints named finger, jaw, thumb, knuckle, pinky; or gripper, hand, index,
middle, ring, little once a gripper or hand frame has come before them): the
fingers of a gripper belong to the hand, not to the arm, so a 7-DOF arm with
a two-finger gripper is one 7-DOF limb, not two 8-DOF ones.  The cut branches,
without repeats, are the *limbs*; each one's *own segment* is its joints below
the last fork.  Then:

* frames named for sensors (imu, laser, lidar, camera, rgbd, sonar, radar,
  velodyne, ultrasound, force-torque, …), for propellers and rotors, for
  sensor mounts (head, neck) and for wheels and casters are never end
  effectors, and a branch whose own segment starts at a joint so named (a
  head pan, a laser tilt, a wheel) is no limb;
* the end effector is the deepest frame of the own segment with a
  conventional end-effector name (tool0, tcp, ee, flange, tool, gripper, hand,
  palm, foot, sole; the most specific wins a tie), else the deepest frame of
  the own segment (the most moving joints between the root and it), the last
  one the model declares there;
* beside limbs of two moving joints or more, a limb of one joint (a torso
  yaw, a wheel suspension) is dropped: it cannot be singular in a useful sense.

Limbs are named after their end-effector frame, which is unique in the model:
``--limb tool0`` and ``--frame tool0`` analyse the same chain.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pinocchio as pin

#: Name tokens of frames that are never end effectors (sensors, mounts, wheels).
EXCLUDED_TOKENS = frozenset(
    {
        "imu",
        "laser",
        "lidar",
        "camera",
        "cam",
        "rgbd",
        "sonar",
        "radar",
        "velodyne",
        "ultrasound",
        "ultrasonic",
        "sensor",
        "ft",
        "fsr",
        "xtion",
        "kinect",
        "realsense",
        "d435",
        "stereo",
        "optical",
        "depth",
        "propeller",
        "rotor",
        "head",
        "neck",
        "wheel",
        "caster",
    }
)
#: Conventional end-effector name tokens, most specific first (the order breaks ties).
PREFERRED_TOKENS: tuple[str, ...] = (
    "tool0",
    "tcp",
    "ee",
    "eef",
    "effector",
    "flange",
    "tool",
    "gripper",
    "hand",
    "palm",
    "foot",
    "sole",
)
#: Name tokens of joints that move fingers or jaws: a limb stops before them.
FINGER_TOKENS = frozenset(
    {
        "finger",
        "fingertip",
        "jaw",
        "jaws",
        "thumb",
        "knuckle",
        "pinky",
    }
)
#: Tokens that name a finger only after a hand or gripper (a spine joint can be "middle").
HAND_TOKENS = frozenset({"gripper", "hand", "index", "middle", "ring", "little"})
_CANDIDATE_TYPES = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)


@dataclass(frozen=True)
class EndEffector:
    """A candidate end-effector frame.

    Attributes:
        frame: frame name; ``frame_id`` its index in ``model.frames``.
        chain: number of moving (1-DOF) joints between the root and the frame.
        preferred: whether the name is a conventional end-effector name.
    """

    frame: str
    frame_id: int
    chain: int
    preferred: bool


@dataclass(frozen=True)
class Limb:
    """A chain from the root (or a held floating base) to one end effector.

    Attributes:
        name: the limb's name, that of its end-effector frame.
        frame: end-effector frame name; ``frame_id`` its index.
        joints: names of the moving joints from the root to the frame, root first.
    """

    name: str
    frame: str
    frame_id: int
    joints: tuple[str, ...]

    @property
    def n(self) -> int:
        """Number of moving joints of the limb."""
        return len(self.joints)


def name_tokens(name: str) -> tuple[str, ...]:
    """Lower-case words of a frame name, split at separators, camelCase, acronyms and
    digits, ``tool0`` kept whole: ``"LF_FOOT"`` → ``("lf", "foot")``,
    ``"TorsoRightIMULink"`` → ``("torso", "right", "imu", "link")``.
    """
    words: list[str] = []
    for part in re.split(r"[^A-Za-z0-9]+", name):
        if not part:
            continue
        if part.lower() == "tool0":
            words.append("tool0")
            continue
        # camelCase and acronym boundaries: "RightIMULink" → Right IMU Link
        spaced = re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", " ", part)
        for w in re.split(r"\s+|(?<=[A-Za-z])(?=[0-9])|(?<=[0-9])(?=[A-Za-z])", spaced):
            if w:
                words.append(w.lower())
    return tuple(words)


def is_excluded(name: str) -> bool:
    """Whether a frame name marks a sensor, a propeller, a sensor mount or a wheel."""
    words = name_tokens(name)
    # Adjacent words joined too: "ultraSound" splits into ultra + sound.
    pairs = [a + b for a, b in zip(words, words[1:])]
    return any(t in EXCLUDED_TOKENS for t in (*words, *pairs))


def preference(name: str) -> int | None:
    """Rank of a conventional end-effector name (0 = most specific), ``None`` if not one."""
    tokens = set(name_tokens(name))
    for rank, t in enumerate(PREFERRED_TOKENS):
        if t in tokens:
            return rank
    return None


#: Name tokens of point contacts: their orientation is no task.
CONTACT_TOKENS = frozenset({"foot", "contact", "tip", "fingertip"})


def default_task(frame: str, n: int) -> str:
    """The task a limb is analysed for when none is given: ``position`` for a point
    contact (a frame named foot, contact or tip) moved by fewer than 6 joints, else
    ``full``.

    A 3-joint leg has a generic rank of 3 in any task, and in the full task its
    angular rows keep that rank when the knee straightens, hiding the singularity
    the foot's position has there.
    """
    point = bool(set(name_tokens(frame)) & CONTACT_TOKENS)
    return "position" if point and n < 6 else "full"


def moving_joints(model: pin.Model) -> list[int]:
    """Indices of the 1-DOF joints, the ones a sweep moves."""
    return [j for j in range(1, model.njoints) if model.joints[j].nv == 1]


def _chain(model: pin.Model, joint: int, moving: set[int]) -> tuple[int, ...]:
    return tuple(j for j in model.supports[joint] if j in moving)


def tips(model: pin.Model) -> list[int]:
    """Moving joints with no moving joint below them, in model order."""
    moving = set(moving_joints(model))
    has_moving_child = set()
    for j in moving:
        for k in model.supports[j]:
            if k != j:
                has_moving_child.add(k)
    return [j for j in sorted(moving) if j not in has_moving_child]


def candidates(model: pin.Model) -> list[EndEffector]:
    """Every frame that could be an end effector: a body or operational frame moved by at
    least one moving joint and not named for a sensor, mount or wheel; model order."""
    moving = set(moving_joints(model))
    out = []
    for fid, f in enumerate(model.frames):
        if f.type not in _CANDIDATE_TYPES or is_excluded(f.name):
            continue
        chain = len(_chain(model, f.parentJoint, moving))
        if chain:
            out.append(EndEffector(f.name, fid, chain, preference(f.name) is not None))
    return out


def _is_finger(model: pin.Model, joint: int, preferred_above: bool) -> bool:
    """Whether a joint moves fingers or jaws of an end effector rather than the limb."""
    tokens = set(name_tokens(model.names[joint]))
    if tokens & FINGER_TOKENS:
        return True
    # "gripper"/"hand" joints: jaws when a gripper or hand frame already comes before them
    # (TALOS's gripper_left_joint), the wrist when none does (Alex's LeftGripperYaw).
    return bool(tokens & HAND_TOKENS) and preferred_above


def _limb_end(model: pin.Model, tip: int, moving: set[int], preferred_at: set[int]) -> int:
    """The last moving joint of the branch to ``tip`` before any finger joint; the tip
    itself when the branch starts with one (the robot is a finger)."""
    end = 0
    for j in model.supports[tip]:
        if j not in moving:
            continue
        above = any(k in preferred_at for k in model.supports[model.parents[j]])
        if _is_finger(model, j, above):
            return end or tip
        end = j
    return end


def _moved_by(model: pin.Model, frame_id: int, moving: set[int]) -> int:
    """The last moving joint supporting a frame (0 for none): its parent joint, or the
    moving joint above it when the parent is a mimic or fixed-in-place joint."""
    chain = _chain(model, model.frames[frame_id].parentJoint, moving)
    return chain[-1] if chain else 0


def end_effectors(model: pin.Model) -> list[EndEffector]:
    """The end effector of each limb, in model order.

    Each tip's branch is cut before its first finger or jaw joint; the branches
    that remain, without repeats, are the limbs.  A branch whose own segment
    (its joints below the last fork) starts at a joint named for a sensor mount
    or a wheel (a head, a laser tilt, a caster) is not a limb.  The end effector
    of a limb is the deepest conventionally named frame of its own segment,
    else the deepest frame there.

    Args:
        model: any Pinocchio model.

    Returns:
        One :class:`EndEffector` per limb (empty when the model has no moving
        joint, or when every branch ends in sensors only).
    """
    moving = set(moving_joints(model))
    pool = candidates(model)
    preferred_at = {model.frames[c.frame_id].parentJoint for c in pool if c.preferred}
    ends = sorted({_limb_end(model, t, moving, preferred_at) for t in tips(model)} - {0})
    below: dict[int, int] = {}
    for e in ends:
        for j in model.supports[e]:
            below[j] = below.get(j, 0) + 1
    found = []
    for e in ends:
        own = [j for j in model.supports[e] if j in moving and below[j] == 1]
        if not own or is_excluded(model.names[own[0]]):
            continue
        # A frame on a mimic joint (no DOF of its own) rides on the moving joint above it.
        mine = [c for c in pool if _moved_by(model, c.frame_id, moving) in set(own)]
        if not mine:
            continue
        named = [c for c in mine if c.preferred]
        pick = named or mine
        deepest = max(c.chain for c in pick)
        level = [c for c in pick if c.chain == deepest]
        # Named: the most specific name, then the first declared (the mount, not what
        # hangs from it); unnamed: the last declared (the tip link, after its parents).
        key = (lambda c: (preference(c.frame), c.frame_id)) if named else (lambda c: -c.frame_id)
        found.append(min(level, key=key))
    if any(c.chain >= 2 for c in found):
        # A branch of one joint beside real limbs is a torso, a wheel suspension or a pan.
        found = [c for c in found if c.chain >= 2]
    return sorted(found, key=lambda c: c.frame_id)


def frame_index(model: pin.Model, frame: str) -> int:
    """Index of the frame named ``frame``.

    Pinocchio lets a joint frame and a body frame share a name; the body or
    operational frame is the one meant then.

    Raises:
        KeyError: no frame has that name.
    """
    ids = [k for k, f in enumerate(model.frames) if f.name == frame]
    if not ids:
        raise KeyError(frame)
    return min(ids, key=lambda k: (model.frames[k].type not in _CANDIDATE_TYPES, k))


def limb_for_frame(model: pin.Model, frame: str) -> Limb:
    """The chain from the root to ``frame`` (its moving joints), named after the frame.

    Raises:
        KeyError: ``frame`` is not a frame of the model.
    """
    fid = frame_index(model, frame)
    moving = set(moving_joints(model))
    joints = _chain(model, model.frames[fid].parentJoint, moving)
    return Limb(frame, frame, fid, tuple(model.names[j] for j in joints))


def limbs(model: pin.Model) -> list[Limb]:
    """The limbs of a model: one per end effector found by :func:`end_effectors`.

    Args:
        model: any Pinocchio model.

    Returns:
        The limbs in model order; a serial arm has one, a quadruped four, a
        humanoid four (two arms, two legs); empty when nothing moves.
    """
    return [limb_for_frame(model, e.frame) for e in end_effectors(model)]


def own_joints(model: pin.Model, frame_id: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """A limb's own joints, below its branch point, and the shared chain above it.

    The *branch point* is the last moving joint of the frame's chain that another
    limb's chain (:func:`limbs`) also holds: the torso of a humanoid, the common
    trunk of a dual-arm robot.  Chains nested in one another (one limb ending
    on another's branch) are the same branch, not a fork.  A limb whose own
    segment would be a single joint keeps its whole chain.

    Args:
        model: any Pinocchio model; frame_id: the end-effector frame.

    Returns:
        ``(own, shared)``: Pinocchio joint ids, root first; ``shared`` is empty
        when the chain forks nowhere.
    """
    moving = set(moving_joints(model))
    mine = _chain(model, model.frames[frame_id].parentJoint, moving)
    others: set[int] = set()
    for e in end_effectors(model):
        chain = set(_chain(model, model.frames[e.frame_id].parentJoint, moving))
        if chain <= set(mine) or set(mine) <= chain:
            continue  # this limb, or one nested in it
        others |= chain
    shared = [k for k, j in enumerate(mine) if j in others]
    if not shared or len(mine) - (shared[-1] + 1) < 2:
        return mine, ()
    cut = shared[-1] + 1
    return mine[cut:], mine[:cut]
