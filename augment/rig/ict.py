"""ICT-FaceKit importer: the ICT Face Model Light (USC ICT, MIT licence) → ``FaceRig`` in metres.

Reads a ``FaceXModel`` folder, or an archive (``.tar.xz``/``.tar.gz``/``.zip``, e.g. the public repository's
GitHub archive) streamed member by member without unpacking. ``resolve_ict_source`` finds the data
(explicit path, ``$AUGMENT_ICT_PATH``, the user cache, then a download); ``ict_rig`` caches the
imported rig as a native ``.npz`` in ``cache_dir()/rigs``.

Decisions
---------
- Expressions: the 53 shapes of ``vertex_indices.json["expressions"]`` in that order. ``cheekRaiser_L/R``
  (not in that list) and ``PupilDilate_L/R`` (not a facial expression) are not imported as shapes
  (``metadata["skipped_shapes"]``); they are read and checked like every OBJ of the folder.
- Parts: ``usemtl`` groups, README vertex ranges, lips from the lip landmarks, pupil from the iris
  geometry (see ``ict_parts``); ``metadata["eyes"]`` has each eye's centre, axis, pupil and iris radius.
- UVs are kept as stored: one unit u-tile per material (see ``metadata["uv_layout"]``).
- Identity k = identity_k − neutral with prior N(0, 1); expression j = expr_j − neutral (cm → m).
- Polygons are fan-split keeping the OBJ winding, which is counter-clockwise seen from outside.
"""

from __future__ import annotations

import hashlib
import json
import lzma
import os
import queue
import tarfile
import threading
import time
import urllib.request
import zipfile
import zlib
from pathlib import Path, PurePosixPath
from typing import Iterator

import numpy as np

from ..errors import InputError
from ..io.paths import atomic_path, cache_dir
from ..io import mesh as objio
from .ict_parts import label_parts
from .model import FaceRig

IMPORTER_VERSION = 5  # bump when the imported rig changes: it keys the native cache
NEUTRAL = "generic_neutral_mesh.obj"
INDICES = "vertex_indices.json"
N_IDENTITY = 100
CM_TO_M = 0.01
DEFAULT_URL = ("https://github.com/USC-ICT/ICT-FaceKit/archive/"
               "da5f95a607f5e6b37755b38d3385d7f2853732e5.tar.gz")
"""Public repository archive at the commit the shared copy was packed from (the ``FaceXModel`` folder)."""
LICENCE = "MIT, Copyright (c) 2020 USC Institute for Creative Technologies (ICT-FaceKit)"
NARROW_FACE = (0, 6706)  # README "Narrow face area" vertex range [0:6705], used for error metrics
# README "Geometry" table as half-open vertex ranges [start, stop); left = the subject's left (+x).
VERTEX_RANGES: dict[str, tuple[int, int]] = {
    "face": (0, 9409), "head_neck": (9409, 11248), "mouth_socket": (11248, 13294),
    "eye_socket_left": (13294, 13678), "eye_socket_right": (13678, 14062), "gums_tongue": (14062, 17039),
    "teeth": (17039, 21451), "eyeball_left": (21451, 23021), "eyeball_right": (23021, 24591),
    "lacrimal_fluid_left": (24591, 24795), "lacrimal_fluid_right": (24795, 24999),
    "eye_blend_left": (24999, 25023), "eye_blend_right": (25023, 25047),
    "eye_occlusion_left": (25047, 25199), "eye_occlusion_right": (25199, 25351),
    "eyelashes_left": (25351, 26035), "eyelashes_right": (26035, 26719),
}
PUPIL_SHAPES = ("PupilDilate_L.obj", "PupilDilate_R.obj")


# ---- reading members from a folder or an archive ---------------------------------------------------
def _wanted(name: str) -> bool:
    """An OBJ or the index JSON of the FaceXModel folder (at the archive root or in a ``FaceXModel`` folder)."""
    p = PurePosixPath(name)
    return (p.suffix == ".obj" or p.name == INDICES) and (len(p.parts) == 1 or p.parent.name == "FaceXModel")


def _folder_of(source: Path) -> Path:
    return source / "FaceXModel" if (source / "FaceXModel" / NEUTRAL).is_file() else source


def _iter_members(source: Path) -> Iterator[tuple[str, str, bytes]]:
    """(basename, name for errors, bytes) of every OBJ and the JSON, in the order the source stores them."""
    if source.is_dir():
        folder = _folder_of(source)
        first = {NEUTRAL: 0, INDICES: 1}  # so every other file is checked as soon as it is read
        for path in sorted(folder.iterdir(), key=lambda p: (first.get(p.name, 2), p.name)):
            if path.is_file() and _wanted(path.name):
                yield path.name, str(path), path.read_bytes()
        return
    if not source.is_file():
        raise InputError(f"ICT source {str(source)!r} does not exist")
    if zipfile.is_zipfile(source):
        with zipfile.ZipFile(source) as zf:
            for info in zf.infolist():
                if _wanted(info.filename):
                    yield PurePosixPath(info.filename).name, f"{source}:{info.filename}", zf.read(info)
        return
    yield from _iter_tar(source)


def _iter_tar(source: Path) -> Iterator[tuple[str, str, bytes]]:
    """Stream a (compressed) tar; a reader thread decompresses (lzma/zlib release the GIL) while the
    caller parses the previous member, so the import takes about max(decompress, parse), not the sum."""
    members: queue.Queue = queue.Queue(maxsize=4)
    stop = threading.Event()

    def read() -> None:
        try:
            with tarfile.open(source, mode="r|*") as tf:
                for member in tf:
                    if stop.is_set():
                        return
                    if member.isfile() and _wanted(member.name):
                        fh = tf.extractfile(member)
                        assert fh is not None
                        members.put((PurePosixPath(member.name).name, f"{source}:{member.name}", fh.read()))
            members.put(None)
        except (tarfile.TarError, EOFError, OSError, zlib.error, lzma.LZMAError) as exc:
            members.put(InputError(f"ICT archive {str(source)!r} is not a readable tar/zip archive ({exc})"))
        except BaseException as exc:  # anything else still reaches the caller instead of hanging it
            members.put(exc if isinstance(exc, Exception) else RuntimeError(repr(exc)))

    reader = threading.Thread(target=read, name="ict-tar-reader", daemon=True)
    reader.start()
    try:
        while (item := members.get()) is not None:
            if isinstance(item, Exception):
                raise item
            yield item
    finally:
        stop.set()
        while reader.is_alive():  # drain so a blocked put() can see the stop flag
            try:
                members.get(timeout=0.1)
            except queue.Empty:
                pass


def _read_indices(data: bytes, name: str) -> tuple[list[str], np.ndarray]:
    try:
        info = json.loads(data)
        expressions = [str(e) for e in info["expressions"]]
        landmarks = np.asarray(info["idx_to_landmark_verts"], dtype=np.int32)
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected JSON with 'expressions' (names) and 'idx_to_landmark_verts' "
                         f"(68 ints) ({exc})") from exc
    if landmarks.shape != (68,):
        raise InputError(f"{name}: 'idx_to_landmark_verts' has {landmarks.size} entries, expected 68")
    return expressions, landmarks


def _expected_files(expressions: list[str]) -> list[str]:
    return [NEUTRAL, *[f"identity{k:03d}.obj" for k in range(N_IDENTITY)], *[f"{e}.obj" for e in expressions]]


# ---- the importer ----------------------------------------------------------------------------------
class _Collector:
    """Receives the members as they stream by; checks each OBJ against the neutral as soon as both are known.

    Only vertices are kept (and, for files that arrive before the neutral, a digest of their faces).
    """

    def __init__(self) -> None:
        self.indices: tuple[list[str], np.ndarray] | None = None
        self.neutral: objio.ObjMesh | None = None
        self.neutral_faces = b""
        self.positions: dict[str, np.ndarray] = {}
        self.pending: list[tuple[str, str, bytes]] = []  # (name, where, face digest) before the neutral

    def add(self, name: str, where: str, data: bytes) -> None:
        if name == INDICES:
            self.indices = _read_indices(data, where)
            return
        if name == NEUTRAL:
            self.neutral = objio.parse_obj(data, where)
            self.neutral_faces = objio.face_section(data)
            if b"\nv " in self.neutral_faces:  # read_shape's shortcut needs the ICT layout: v, vt, then faces
                raise InputError(f"{where}: 'v' lines after the first face; expected the ICT-FaceKit layout")
            for pending_name, pending_where, digest in self.pending:
                self._check(pending_name, pending_where, digest == _digest(self.neutral_faces))
            self.pending.clear()
            return
        if self.neutral is None:  # an archive that stores shapes before the neutral: keep a digest only
            self.positions[name], faces = objio.read_shape(data, where)
            self.pending.append((name, where, _digest(faces)))
            return
        verts, faces = objio.read_shape(data, where, self.neutral.vertices.shape[0])
        self.positions[name] = verts
        self._check(name, where, faces == self.neutral_faces)

    def _check(self, name: str, where: str, same_faces: bool) -> None:
        assert self.neutral is not None
        nv, got = self.neutral.vertices.shape[0], self.positions[name].shape[0]
        if got != nv:
            raise InputError(f"{where}: has {got} vertices, expected {nv} like {NEUTRAL} (truncated or a different mesh)")
        if not same_faces:  # every ICT OBJ repeats the neutral's polygons byte for byte
            raise InputError(f"{where}: its polygons differ from {NEUTRAL} (truncated or a different topology)")


def _digest(data: bytes) -> bytes:
    return hashlib.blake2b(data, digest_size=16).digest()


def import_ict(source: Path | str, n_identity: int | None = None) -> FaceRig:
    """Import the ICT Face Model Light from a ``FaceXModel`` folder or an archive holding one.

    n_identity: keep only the first N of the 100 identity modes (None keeps all).
    Raises ``InputError`` naming the file for a missing, truncated or mismatched OBJ.
    """
    source = Path(source).expanduser()
    t0 = time.perf_counter()
    label = str(source)
    # The expression list lives in vertex_indices.json, which an archive may store after the OBJs, so
    # every OBJ is read as it streams by (only its vertices are kept).
    got = _Collector()
    for name, where, data in _iter_members(source):
        got.add(name, where, data)
    if got.indices is None:
        raise InputError(f"ICT source {label!r}: no {INDICES} found (expected the FaceXModel folder)")
    if got.neutral is None:
        raise InputError(f"ICT source {label!r}: no {NEUTRAL} found (expected the FaceXModel folder)")
    expressions, landmarks = got.indices
    missing = [f for f in _expected_files(expressions) if f not in got.positions and f != NEUTRAL]
    if missing:
        raise InputError(f"ICT source {label!r}: missing {len(missing)} files, e.g. {missing[:3]}")
    rig = _build_rig(got.neutral, got.positions, expressions, landmarks, n_identity, label)
    rig.metadata["import_seconds"] = round(time.perf_counter() - t0, 3)
    return rig


def _build_rig(mesh: objio.ObjMesh, positions: dict[str, np.ndarray], expressions: list[str],
               landmarks: np.ndarray, n_identity: int | None, label: str) -> FaceRig:
    neutral = mesh.vertices  # (V, 3) cm, float64
    k = N_IDENTITY if n_identity is None else int(n_identity)
    if not 0 <= k <= N_IDENTITY:
        raise InputError(f"identities: expected 0..{N_IDENTITY}, got {n_identity}")
    identity = np.stack([positions[f"identity{i:03d}.obj"] - neutral for i in range(k)]) if k else np.zeros((0, *neutral.shape))
    expression = np.stack([positions[f"{e}.obj"] - neutral for e in expressions])
    pupil = [positions[p] - neutral for p in PUPIL_SHAPES if p in positions]
    tri_corners, tri_poly = objio.fan_triangulate(mesh.polygon_offsets, mesh.polygon_vertices)
    triangles = mesh.polygon_vertices[tri_corners].astype(np.int32)
    if (mesh.polygon_uvs < 0).any():
        raise InputError(f"{label}:{NEUTRAL}: every face corner needs a texture coordinate (f v/vt)")
    triangle_uvs = mesh.uvs[mesh.polygon_uvs[tri_corners]].astype(np.float32)  # (F, 3, 2)
    groups = [mesh.groups[g] for g in mesh.polygon_groups[tri_poly]]
    triangle_parts, vertex_parts, part_info = label_parts(
        neutral * CM_TO_M, triangles, tri_poly, mesh.polygon_offsets, mesh.polygon_vertices, triangle_uvs, groups,
        landmarks, pupil)
    metadata = {
        "source": label,
        "source_name": "ICT Face Model Light (ICT-FaceKit FaceXModel)",
        "licence": LICENCE,
        "importer": f"augment.rig.ict v{IMPORTER_VERSION}",
        "face_region": list(range(*NARROW_FACE)),
        "face_region_note": "README 'Narrow face area' vertices [0:6705]",
        "vertex_ranges": {part: list(span) for part, span in VERTEX_RANGES.items()},
        "skipped_shapes": [n[:-4] for n in sorted(positions) if _is_extra_shape(n, expressions)],
        **part_info,
        "uv_layout": "as in the OBJ: v in [0, 1], u in one unit tile per material (UDIM-like: face and eyes 0, "
                     "back of head and mouth socket 1, gums/tongue 2, teeth 3, eye overlays 0/4/5, eyelashes 6); "
                     "eyes overlap the face tile and use their own textures",
    }
    return FaceRig(
        name="ict",
        canonical=(neutral * CM_TO_M).astype(np.float32),
        identity_basis=(identity * CM_TO_M).astype(np.float32),
        expression_basis=(expression * CM_TO_M).astype(np.float32),
        expression_names=tuple(expressions),
        triangles=triangles,
        triangle_uvs=triangle_uvs,
        triangle_parts=triangle_parts,
        vertex_parts=vertex_parts,
        landmarks=landmarks.astype(np.int32),
        polygon_offsets=mesh.polygon_offsets.astype(np.int32),
        polygon_vertices=mesh.polygon_vertices.astype(np.int32),
        source_units="cm",
        metadata=metadata,
    )


def _is_extra_shape(name: str, expressions: list[str]) -> bool:
    return not name.startswith("identity") and name[:-4] not in expressions


# ---- finding the data: explicit, environment, cache, download ----------------------------------------
def _looks_like_ict(path: Path) -> bool:
    if path.is_dir():
        return (path / NEUTRAL).is_file() or (path / "FaceXModel" / NEUTRAL).is_file()
    return path.is_file() and path.name.endswith((".tar.xz", ".tar.gz", ".tgz", ".tar", ".zip"))


def resolve_ict_source(explicit: Path | str | None = None, url: str | None = None) -> Path:
    """Where the ICT data is: ``explicit``, then ``$AUGMENT_ICT_PATH``, then ``cache_dir()/ict``, then a download.

    The download URL is ``url``, else ``$AUGMENT_ICT_URL``, else ``DEFAULT_URL`` (the public GitHub
    archive); it is saved atomically into ``cache_dir()/ict/`` and that archive is returned.
    """
    found = find_ict_source(explicit)
    if found is not None:
        return found
    return download_ict(url or os.environ.get("AUGMENT_ICT_URL") or DEFAULT_URL)


def find_ict_source(explicit: Path | str | None = None) -> Path | None:
    """``resolve_ict_source`` without the download: the local ICT data, or None where there is none."""
    for value, what in ((explicit, "ICT source"), (os.environ.get("AUGMENT_ICT_PATH"), "$AUGMENT_ICT_PATH")):
        if value:
            path = Path(value).expanduser()
            if not _looks_like_ict(path):
                raise InputError(f"{what} {str(path)!r}: expected a FaceXModel folder (with {NEUTRAL}) "
                                 f"or a .tar.xz/.tar.gz/.zip archive of one")
            return path
    return _cached_source(cache_dir() / "ict")


def _cached_source(folder: Path) -> Path | None:
    has_data = (folder / NEUTRAL).is_file() or (folder / "FaceXModel" / INDICES).is_file()
    if _looks_like_ict(folder) and folder.is_dir() and has_data:
        return folder
    if folder.is_dir():
        archives = sorted(p for p in folder.iterdir() if not p.name.startswith(".") and _looks_like_ict(p))
        if archives:
            return archives[0]
    return None


def download_ict(url: str, folder: Path | None = None) -> Path:
    """Download ``url`` into ``folder`` (default ``cache_dir()/ict``) atomically; returns the file."""
    folder = cache_dir() / "ict" if folder is None else folder
    name = PurePosixPath(urllib.request.url2pathname(url.split("?")[0])).name or "ict-facekit.tar.gz"
    if not name.endswith((".tar.xz", ".tar.gz", ".tgz", ".tar", ".zip")):
        name += ".tar.gz"
    target = folder / name
    try:
        with urllib.request.urlopen(url, timeout=60) as response, atomic_path(target) as tmp:
            with open(tmp, "wb") as out:
                while chunk := response.read(1 << 20):
                    out.write(chunk)
    except OSError as exc:  # URLError is an OSError
        raise InputError(f"could not download the ICT-FaceKit from {url!r} ({exc}); pass a local folder or "
                         f"archive, set $AUGMENT_ICT_PATH, or choose another --url / $AUGMENT_ICT_URL") from exc
    return target


def _source_key(source: Path) -> str:
    """Cache key: size and mtime of the archive, or of every file in the folder, plus the importer version."""
    if source.is_dir():
        folder = _folder_of(source)
        stats = [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.iterdir()) if p.is_file()]
    else:
        st = source.stat()
        stats = [(source.name, st.st_size, st.st_mtime_ns)]
    text = json.dumps([IMPORTER_VERSION, str(source.resolve()), stats])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def ict_rig(source: Path | str | None = None, url: str | None = None) -> FaceRig:
    """The ICT rig, imported once and then loaded from ``cache_dir()/rigs/ict-<key>.npz`` (well under a second)."""
    from .io import load_rig, save_rig

    src = resolve_ict_source(source, url)
    cached = cache_dir() / "rigs" / f"ict-{_source_key(src)}.npz"
    if cached.is_file():
        try:
            return load_rig(cached)
        except InputError:
            cached.unlink(missing_ok=True)  # corrupt cache entry: import again
    rig = import_ict(src)
    save_rig(rig, cached)
    return rig
