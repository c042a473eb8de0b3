"""Contact sheet of the built-in head (docs/builtin_head.png): front, 3/4 and side views, expressions, identities.

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 python docs/make_builtin_sheet.py [--out PATH]

A preview only (diffuse colours per part, one key light and a dim ambient); the renderer proper is
``augment.render``. Falls back to the ``scalar_rgb`` variant when LLVM is not available.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

PART_COLOURS = {
    "skin": (0.72, 0.50, 0.40), "lips": (0.62, 0.28, 0.27), "sclera": (0.85, 0.83, 0.80),
    "iris": (0.22, 0.32, 0.45), "pupil": (0.01, 0.01, 0.01), "teeth": (0.88, 0.86, 0.78),
    "gums_tongue": (0.65, 0.25, 0.28), "mouth_interior": (0.20, 0.05, 0.05),
    "eyelashes": (0.05, 0.04, 0.03), "eye_overlay": (0.8, 0.8, 0.8), "other": (0.5, 0.5, 0.5),
}


def _mitsuba():
    os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
    import mitsuba as mi

    try:
        mi.set_variant("llvm_ad_rgb")
    except (ImportError, AttributeError):
        mi.set_variant("scalar_rgb")
    return mi


def render(vertices: np.ndarray, triangles: np.ndarray, triangle_parts: np.ndarray, *, yaw_deg: float = 0.0,
           pitch_deg: float = 0.0, size: int = 320, spp: int = 32, fov: float = 19.0, distance: float = 0.75,
           target=(0.0, -0.02, 0.0)) -> np.ndarray:
    """(size, size, 3) float sRGB-ish image of the mesh seen from yaw/pitch degrees (0 = frontal)."""
    from augment.rig.model import PART_NAMES

    mi = _mitsuba()
    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    eye = np.array(target) + distance * np.array([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)])
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 4},
        "sensor": {"type": "perspective", "fov": fov,
                   "to_world": mi.ScalarTransform4f().look_at(origin=eye.tolist(), target=list(target), up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": size, "height": size, "pixel_format": "rgb"},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "ambient": {"type": "constant", "radiance": {"type": "rgb", "value": [0.35, 0.36, 0.40]}},
        "key": {"type": "directional", "direction": [-0.45, -0.35, -1.0],
                "irradiance": {"type": "rgb", "value": [2.4, 2.3, 2.2]}},
        "fill": {"type": "directional", "direction": [0.8, -0.1, -0.4], "irradiance": {"type": "rgb", "value": [0.5, 0.5, 0.6]}},
    }
    normals = vertex_normals(vertices, triangles)
    for pid, name in enumerate(PART_NAMES):
        sel = np.flatnonzero(triangle_parts == pid)
        if sel.size == 0 or name == "eye_overlay":
            continue
        tris = triangles[sel]
        used, inv = np.unique(tris, return_inverse=True)
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(PART_COLOURS[name])}}
        if name in ("eyelashes", "mouth_interior", "gums_tongue"):
            bsdf = {"type": "twosided", "bsdf": bsdf}
        props = mi.Properties()
        props["bsdf"] = mi.load_dict(bsdf)
        mesh = mi.Mesh(name, vertex_count=used.size, face_count=sel.size, props=props, has_vertex_normals=True)
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(vertices[used].astype(np.float32).ravel())
        params["vertex_normals"] = mi.Float(normals[used].astype(np.float32).ravel())
        params["faces"] = mi.UInt32(inv.reshape(-1, 3).astype(np.uint32).ravel())
        params.update()
        scene[f"part_{name}"] = mesh
    img = np.array(mi.render(mi.load_dict(scene)))
    return np.clip(img, 0, 1) ** (1 / 2.2)


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(V, 3) area-weighted unit vertex normals over the whole mesh (smooth across part boundaries)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    out = np.zeros_like(vertices, dtype=np.float64)
    for k in range(3):
        np.add.at(out, triangles[:, k], n)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "builtin_head.png"))
    ap.add_argument("--size", type=int, default=200)
    ap.add_argument("--spp", type=int, default=64)
    args = ap.parse_args(argv)
    sheet = contact_sheet(args.size, args.spp)
    from PIL import Image

    from augment.io.paths import atomic_path

    # a 256-colour palette keeps the sheet under 1 MB (render noise defeats plain PNG compression)
    img = Image.fromarray((sheet * 255 + 0.5).astype(np.uint8)).quantize(colors=256, dither=Image.Dither.NONE)
    with atomic_path(args.out) as tmp:
        img.save(tmp, format="PNG", optimize=True)
    print(f"wrote {args.out} ({Path(args.out).stat().st_size / 1e3:.0f} kB)")
    return 0


def contact_sheet(size: int, spp: int) -> np.ndarray:
    """Rows of labelled tiles: views of the neutral head, expressions, identities at ±2σ."""
    from augment.rig.builtin import builtin_rig

    rig = builtin_rig()
    names = rig.expression_names

    def expr(**w: float) -> np.ndarray:
        e = np.zeros(len(names), np.float32)
        for k, v in w.items():
            e[names.index(k)] = v
        return e

    def ident(k: int, s: float) -> np.ndarray:
        a = np.zeros(rig.n_identity, np.float32)
        a[k] = s
        return a

    tiles = [
        (None, None, 0, "neutral front"), (None, None, 35, "neutral 3/4"), (None, None, 90, "neutral side"),
        (None, expr(jawOpen=1.0), 20, "jawOpen"), (None, expr(eyeBlink_L=1.0), 0, "eyeBlink_L"),
        (None, expr(mouthSmile_L=1.0, mouthSmile_R=1.0), 20, "mouthSmile_L+R"),
        (None, expr(eyeLookUp_L=1.0, eyeLookUp_R=1.0), 0, "eyeLookUp"),
        (None, expr(mouthFunnel=1.0, jawOpen=0.2), 35, "mouthFunnel"),
        (None, expr(browInnerUp_L=1, browInnerUp_R=1, eyeWide_L=1, eyeWide_R=1, jawOpen=0.4), 0, "surprise"),
        (None, expr(browDown_L=1, browDown_R=1, noseSneer_L=1, noseSneer_R=1, mouthFrown_L=1, mouthFrown_R=1), 0, "frown"),
        (None, expr(cheekPuff_L=1, cheekPuff_R=1), 35, "cheekPuff"),
        (None, expr(eyeLookOut_L=1, eyeLookIn_R=1, mouthLeft=1, jawLeft=1), 0, "look left"),
        (None, expr(mouthPucker=1.0), 60, "mouthPucker"),
        (None, expr(eyeSquint_L=1, eyeSquint_R=1, cheekSquint_L=1, cheekSquint_R=1, mouthSmile_L=1, mouthSmile_R=1,
                    jawOpen=0.25), 0, "laugh"),
        (None, expr(jawOpen=0.5, mouthStretch_L=1, mouthStretch_R=1, mouthLowerDown_L=1, mouthLowerDown_R=1), 20, "stretch"),
        (None, expr(eyeLookDown_L=1, eyeLookDown_R=1), 0, "eyeLookDown"),
    ]
    tiles += _take_tiles(rig)
    id_names = rig.metadata.get("identity_names", [f"id{k}" for k in range(rig.n_identity)])
    for k in range(rig.n_identity):
        tiles.append((ident(k, 2.0), None, 25, f"{id_names[k]} +2σ"))
        tiles.append((ident(k, -2.0), None, 25, f"{id_names[k]} -2σ"))
    images = []
    for a, e, yaw, label in tiles:
        v = rig.evaluate(a, e)
        img = render(v, rig.triangles, rig.triangle_parts, yaw_deg=yaw, size=size, spp=spp, distance=0.62,
                     target=(0.0, -0.015, 0.03))
        images.append(_label(img, label))
    cols = 6
    rows = -(-len(images) // cols)
    sheet = np.full((rows * size, cols * size, 3), 0.6, np.float32)
    for i, img in enumerate(images):
        r, c = divmod(i, cols)
        sheet[r * size:(r + 1) * size, c * size:(c + 1) * size] = img
    return sheet


TAKE = REPO.parent / "shared" / "performances" / "livelinkface-alexdjulin" / "apfel.csv"


def _take_tiles(rig, n: int = 6) -> list:
    """Frames of a real Live Link take (the most expressive ones, spread over the take), if it is here."""
    if not TAKE.is_file():
        return []
    from augment.perf.livelink import import_take

    take = import_take(TAKE, rig, 30.0)
    w = take.weights
    activity = w.sum(1)
    chunks = np.array_split(np.arange(len(w)), n)
    frames = [int(c[np.argmax(activity[c])]) for c in chunks]
    return [(None, w[f], 15, f"{TAKE.stem}.csv frame {f}") for f in frames]


def _label(img: np.ndarray, text: str) -> np.ndarray:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    h, w = img.shape[:2]
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(img)
    ax.text(6, 16, text, color="white", fontsize=9, bbox={"facecolor": "black", "alpha": 0.5, "pad": 2})
    ax.axis("off")
    fig.canvas.draw()
    out = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(np.float32) / 255.0
    plt.close(fig)
    return out[:h, :w]


if __name__ == "__main__":
    sys.exit(main())
