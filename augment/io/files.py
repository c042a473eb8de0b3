"""Readers and writers of images (PNG, EXR via OpenImageIO), arrays (NPZ), JSON and YAML (meshes:
``io.mesh``). Writes are atomic.

Images are (H, W) or (H, W, C) numpy arrays. PNG takes uint8 or uint16; EXR takes float32 (or
float16) with named channels, so one multi-channel EXR can hold rgb, depth, normals and ids.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from .npz import write_npz  # noqa: F401  (re-exported beside the other writers)
from .paths import atomic_path

_PNG_TYPES = {np.dtype(np.uint8): "UINT8", np.dtype(np.uint16): "UINT16"}


def _as_hwc(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        return image[..., None]
    if image.ndim != 3:
        raise InputError(f"image must be (H, W) or (H, W, C), got shape {image.shape}")
    return image


def write_png(path: Path | str, image: np.ndarray) -> Path:
    """uint8 or uint16 (H, W[, C]) → PNG, atomically."""
    import OpenImageIO as oiio

    img = np.ascontiguousarray(_as_hwc(np.asarray(image)))
    if img.dtype not in _PNG_TYPES:
        raise InputError(f"PNG {str(path)!r}: expected uint8 or uint16 pixels, got {img.dtype}")
    spec = oiio.ImageSpec(img.shape[1], img.shape[0], img.shape[2], getattr(oiio, _PNG_TYPES[img.dtype]))
    return _write(Path(path), spec, img)


def write_exr(path: Path | str, channels: Mapping[str, np.ndarray], half: bool = False) -> Path:
    """Named float arrays of one size → one multi-channel EXR (zip compressed), atomically.

    ``{"rgb": (H, W, 3), "depth": (H, W)}`` becomes channels ``R, G, B, depth``; other multi-channel
    arrays become ``name.x``/``name.y``/``name.z`` (``normal.x`` …) or ``name.0`` … .
    """
    import OpenImageIO as oiio

    names: list[str] = []
    planes: list[np.ndarray] = []
    shape: tuple[int, int] | None = None
    for key, arr in channels.items():
        a = _as_hwc(np.asarray(arr, dtype=np.float32))
        if shape is None:
            shape = a.shape[:2]
        elif a.shape[:2] != shape:
            raise InputError(f"EXR {str(path)!r}: channel {key!r} is {a.shape[:2]}, expected {shape}")
        names.extend(_channel_names(key, a.shape[2]))
        planes.append(a)
    if shape is None:
        raise InputError(f"EXR {str(path)!r}: no channels given")
    img = np.ascontiguousarray(np.concatenate(planes, axis=2))
    spec = oiio.ImageSpec(shape[1], shape[0], img.shape[2], oiio.HALF if half else oiio.FLOAT)
    spec.channelnames = tuple(names)
    spec.attribute("compression", "zip")
    return _write(Path(path), spec, img)


def _channel_names(key: str, n: int) -> list[str]:
    if key == "rgb" and n == 3:
        return ["R", "G", "B"]
    if key == "rgba" and n == 4:
        return ["R", "G", "B", "A"]
    if n == 1:
        return [key]
    suffix = "xyzw" if n <= 4 else [str(i) for i in range(n)]
    return [f"{key}.{suffix[i]}" for i in range(n)]


def _write(path: Path, spec: Any, pixels: np.ndarray) -> Path:
    import OpenImageIO as oiio

    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec) or not out.write_image(pixels):
            msg = oiio.geterror() if out is None else out.geterror()
            raise OSError(f"could not write {str(path)!r}: {msg}")
        out.close()
    return path


def read_image(path: Path | str) -> tuple[np.ndarray, tuple[str, ...]]:
    """Any image OpenImageIO reads → ((H, W, C) array in its stored type, channel names)."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise InputError(f"could not read image {str(path)!r}: {oiio.geterror()}")
    try:
        spec = inp.spec()
        pixels = inp.read_image(format=spec.format)
        if pixels is None:
            raise InputError(f"could not read image {str(path)!r}: {inp.geterror()}")
        return np.asarray(pixels), tuple(spec.channelnames)
    finally:
        inp.close()


def write_text(path: Path | str, text: str) -> Path:
    with atomic_path(Path(path)) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: Path | str, obj: Any, allow_nan: bool = True) -> Path:
    """JSON (sorted keys; numpy values as Python numbers and lists, paths as strings), atomically;
    ``allow_nan=False`` refuses NaN and infinities (strict JSON) with a ValueError."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default, allow_nan=allow_nan) + "\n")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def sha256_file(path: Path | str) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_json(path: Path | str) -> Any:
    return json.loads(Path(path).read_text())


def read_format_json(path: Path | str, fmt: str, what: str) -> dict[str, Any]:
    """A JSON object whose ``format`` field is ``fmt``; an ``InputError`` naming the file and ``what``
    it should hold otherwise (unreadable, not JSON, another format)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{str(path)!r}: cannot read {what} ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != fmt:
        raise InputError(f"{str(path)!r}: not a {fmt} file")
    return data


def read_yaml(path: Path | str, what: str = "file") -> dict[str, Any]:
    """A YAML mapping from ``path`` (``yaml.SafeLoader``, strict: ``io.strict_yaml``); errors name the
    kind of file (``what``), the file and the line."""
    import yaml

    from .strict_yaml import load

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} {str(path)!r} does not exist or is not a file")
    try:
        data = load(path.read_text(), f"{what} {str(path)!r}")
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{what} {str(path)!r}{where}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {str(path)!r}: not a text file ({exc})") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"{what} {str(path)!r}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def srgb8_to_linear(img: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 sRGB → float32 linear."""
    s = img.astype(np.float32) / 255.0
    return np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4).astype(np.float32)


def read_linear_rgb(path: Path | str, what: str) -> np.ndarray:
    """(H, W, 3) float32 linear RGB of any image OpenImageIO reads; 8-bit images are taken as sRGB."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise InputError(f"{what} {str(path)!r}: not a readable image ({oiio.geterror()})")
    try:
        spec = inp.spec()
        is8 = spec.format == oiio.UINT8
        data = inp.read_image(oiio.UINT8 if is8 else oiio.FLOAT)
    finally:
        inp.close()
    if data is None or data.ndim != 3 or data.shape[2] < 3:
        raise InputError(f"{what} {str(path)!r}: expected an RGB image, got shape {getattr(data, 'shape', None)}")
    rgb = data[:, :, :3]
    return srgb8_to_linear(rgb) if is8 else np.ascontiguousarray(rgb, dtype=np.float32)
