"""Blend-shape naming: ARKit / Live Link Face PascalCase names ↔ rig camelCase ``_L``/``_R`` names."""

from __future__ import annotations

import re

# Apple's 52 ARKit blend shapes in rig style (camelCase with _L/_R), in ARKit documentation order.
ARKIT_SHAPES: tuple[str, ...] = (
    "eyeBlink_L", "eyeLookDown_L", "eyeLookIn_L", "eyeLookOut_L", "eyeLookUp_L", "eyeSquint_L", "eyeWide_L",
    "eyeBlink_R", "eyeLookDown_R", "eyeLookIn_R", "eyeLookOut_R", "eyeLookUp_R", "eyeSquint_R", "eyeWide_R",
    "jawForward", "jawLeft", "jawRight", "jawOpen",
    "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft", "mouthRight",
    "mouthSmile_L", "mouthSmile_R", "mouthFrown_L", "mouthFrown_R", "mouthDimple_L", "mouthDimple_R",
    "mouthStretch_L", "mouthStretch_R", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthPress_L", "mouthPress_R", "mouthLowerDown_L", "mouthLowerDown_R", "mouthUpperUp_L", "mouthUpperUp_R",
    "browDown_L", "browDown_R", "browInnerUp", "browOuterUp_L", "browOuterUp_R",
    "cheekPuff", "cheekSquint_L", "cheekSquint_R", "noseSneer_L", "noseSneer_R", "tongueOut",
)

# ARKit shapes that some rigs (ICT-FaceKit) split into a left and a right half.
SPLIT_SHAPES: dict[str, tuple[str, str]] = {
    "browInnerUp": ("browInnerUp_L", "browInnerUp_R"),
    "cheekPuff": ("cheekPuff_L", "cheekPuff_R"),
}

_SIDE = re.compile(r"^(?P<stem>.+?)(?P<side>Left|Right)$")


def livelink_to_rig_name(name: str) -> str:
    """``EyeBlinkLeft`` → ``eyeBlink_L``; ``JawOpen`` → ``jawOpen``; ``BrowInnerUp`` → ``browInnerUp``.

    ``JawLeft``/``MouthRight`` stay ``jawLeft``/``mouthRight``: there Left/Right is a direction, not a side.
    """
    camel = name[:1].lower() + name[1:]
    if camel in ARKIT_SHAPES:
        return camel
    m = _SIDE.match(name)
    stem, side = (m.group("stem"), "_L" if m.group("side") == "Left" else "_R") if m else (name, "")
    return stem[:1].lower() + stem[1:] + side


def map_onto_rig(source_names: list[str] | tuple[str, ...], rig_names: list[str] | tuple[str, ...]
                 ) -> tuple[list[tuple[int, int]], list[str]]:
    """Pairs (source column, rig channel) that carry a source channel onto a rig, and the dropped names.

    Source names may be Live Link PascalCase or rig style. A shape the rig splits into sides
    (``browInnerUp`` → ``browInnerUp_L`` + ``browInnerUp_R``) feeds both halves.
    Names the rig lacks (``tongueOut`` on ICT) are returned as dropped.
    """
    index = {n: i for i, n in enumerate(rig_names)}
    pairs: list[tuple[int, int]] = []
    dropped: list[str] = []
    for col, raw in enumerate(source_names):
        name = raw if raw in index else livelink_to_rig_name(raw)
        if name in index:
            pairs.append((col, index[name]))
        elif name in SPLIT_SHAPES and all(s in index for s in SPLIT_SHAPES[name]):
            pairs.extend((col, index[s]) for s in SPLIT_SHAPES[name])
        else:
            dropped.append(raw)
    return pairs, dropped
