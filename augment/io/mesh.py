"""Meshes as files, in plain numpy (no trimesh): a fast Wavefront OBJ reader (vertices, UVs, polygons,
materials) and writers of one mesh as OBJ or binary PLY.

The reader takes what face meshes need: ``v`` (extra columns such as vertex colours are ignored),
``vt``, ``f`` with ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` corners (negative indices allowed), and
``usemtl`` groups. Normals, smoothing groups and object names are skipped. Errors are
``InputError`` naming the file and the line. Every writer writes atomically.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .paths import atomic_path

_NOT_VERTEX_LINE = re.compile(rb"\n(?!v )")


@dataclass(frozen=True, eq=False)
class ObjMesh:
    """A parsed OBJ. Indices are 0-based int32."""

    vertices: np.ndarray
    """(V, 3) float64 positions in the file's units."""
    uvs: np.ndarray
    """(U, 2) float64 texture coordinates (``vt``), possibly empty."""
    polygon_offsets: np.ndarray
    """(P + 1,) polygon p has corners ``[offsets[p]:offsets[p + 1]]`` of the corner arrays."""
    polygon_vertices: np.ndarray
    """(N,) vertex index per polygon corner."""
    polygon_uvs: np.ndarray
    """(N,) uv index per corner, -1 where the corner has none."""
    polygon_groups: np.ndarray
    """(P,) int32 index into ``groups`` (the ``usemtl`` active for each polygon)."""
    groups: tuple[str, ...]
    """Material names in order of first use; ``""`` for polygons before any ``usemtl``."""

    @property
    def n_polygons(self) -> int:
        return int(self.polygon_offsets.shape[0] - 1)


def _line_of(data: bytes, pos: int) -> int:
    return data.count(b"\n", 0, pos) + 1


def _parse_numbers(block: bytes) -> np.ndarray | None:
    """Whitespace-separated floats of ``block`` or None if something in it is not a number."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return np.fromstring(block, dtype=np.float64, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


def _records_slow(data: bytes, tag: bytes, width: int, name: str) -> np.ndarray:
    """Line-by-line parse of every ``tag`` record; first ``width`` numbers each. Names the bad line."""
    rows = []
    pos = 0
    prefix = tag + b" "
    for lineno, line in enumerate(data.split(b"\n"), start=1):
        if not line.startswith(prefix):
            pos += len(line) + 1
            continue
        fields = line.split()[1:]
        try:
            values = [float(x) for x in fields[:width]]
        except ValueError:
            raise InputError(f"{name}: line {lineno}: cannot parse {line[:80].decode(errors='replace')!r} "
                             f"as '{tag.decode()}' with {width} numbers") from None
        if len(values) < width or not np.isfinite(values).all():
            raise InputError(f"{name}: line {lineno}: expected {width} finite numbers after '{tag.decode()}', "
                             f"got {line[:80].decode(errors='replace')!r} (truncated file?)")
        rows.append(values)
    return np.asarray(rows, dtype=np.float64).reshape(-1, width)


def _records(data: bytes, tag: bytes, width: int, name: str) -> np.ndarray:
    """(n, width) float64 of the ``tag`` lines. Fast path: one contiguous block of exactly ``width`` columns."""
    head = tag + b" "
    start = 0 if data.startswith(head) else data.find(b"\n" + head) + 1
    if start == 0 and not data.startswith(head):
        return np.zeros((0, width))
    not_tag = re.compile(rb"\n(?!" + re.escape(head) + rb")") if tag != b"v" else _NOT_VERTEX_LINE
    m = not_tag.search(data, start)
    end = len(data) if m is None else m.start() + 1
    if data.find(b"\n" + head, end - 1) >= 0:  # records are not contiguous: take the careful path
        return _records_slow(data, tag, width, name)
    block = data[start:end]
    n_lines = block.count(b"\n") + (0 if block.endswith(b"\n") else 1)
    numbers = _parse_numbers(block.replace(head, b" "))
    if numbers is None or numbers.shape[0] != n_lines * width or not np.isfinite(numbers).all():
        return _records_slow(data, tag, width, name)
    return numbers.reshape(n_lines, width)


def read_vertices(data: bytes, name: str, expected: int | None = None) -> np.ndarray:
    """(V, 3) float64 ``v`` positions of OBJ text ``data``; ``name`` is used in errors.

    ``expected`` checks the count so a truncated or foreign mesh is refused.
    """
    verts = _records(data, b"v", 3, name)
    if expected is not None and verts.shape[0] != expected:
        raise InputError(f"{name}: has {verts.shape[0]} vertices, expected {expected} (truncated or a different mesh)")
    return verts


def _face_start(data: bytes, after: int = 0) -> int:
    """Index of the newline before the first ``usemtl`` or ``f`` line at or after ``after`` (or len(data))."""
    u = data.find(b"\nusemtl ", after)
    f = data.find(b"\nf ", after, u if u >= 0 else len(data))
    return f if f >= 0 else (u if u >= 0 else len(data))


def read_shape(data: bytes, name: str, expected: int | None = None) -> tuple[np.ndarray, bytes]:
    """(V, 3) vertices and the face section (bytes) of a blend-shape OBJ, scanning the text as little as
    possible: the ``v`` block, then only up to the first face line. The caller compares the face section
    with the neutral's (equal bytes: same polygons), which is also what proves no ``v`` line hides in it.
    """
    start = 0 if data.startswith(b"v ") else data.find(b"\nv ") + 1
    m = _NOT_VERTEX_LINE.search(data, start)
    end = len(data) if m is None else m.start() + 1
    faces_at = _face_start(data, max(end - 1, 0))
    verts = None
    if start or data.startswith(b"v "):
        if data.find(b"\nv ", end - 1, faces_at) < 0:  # contiguous up to the faces
            block = data[start:end]
            n_lines = block.count(b"\n") + (0 if block.endswith(b"\n") else 1)
            numbers = _parse_numbers(block.replace(b"v ", b" "))
            if numbers is not None and numbers.shape[0] == 3 * n_lines and np.isfinite(numbers).all():
                verts = numbers.reshape(n_lines, 3)
    if verts is None:
        verts = _records(data, b"v", 3, name)
    if expected is not None and verts.shape[0] != expected:
        raise InputError(f"{name}: has {verts.shape[0]} vertices, expected {expected} (truncated or a different mesh)")
    return verts, data[faces_at:] if faces_at < len(data) else b""


def _face_section(data: bytes) -> bytes:
    """The bytes from the first ``usemtl`` or ``f`` line to the end (to compare topology cheaply)."""
    cut = [p for p in (data.find(b"\nusemtl "), data.find(b"\nf ")) if p >= 0]
    return data[min(cut):] if cut else b""


def parse_obj(data: bytes, name: str) -> ObjMesh:
    """Parse OBJ text (bytes). ``name`` (the file) is used in every error message."""
    verts = read_vertices(data, name)
    uvs = _records(data, b"vt", 2, name) if b"\nvt " in data or data.startswith(b"vt ") else np.zeros((0, 2))
    nv, nt = verts.shape[0], uvs.shape[0]
    offsets, corner_v, corner_t, poly_group = [0], [], [], []
    groups: dict[str, int] = {}
    current = -1
    section = _face_section(data)
    first_line = _line_of(data, len(data) - len(section)) if section else 0
    for lineno, line in enumerate(section.split(b"\n"), start=first_line):
        if line.startswith(b"usemtl"):
            mat = line[6:].strip().decode(errors="replace")
            current = groups.setdefault(mat, len(groups))
            continue
        if not line.startswith(b"f "):
            continue
        corners = line.split()[1:]
        if len(corners) < 3:
            raise InputError(f"{name}: line {lineno}: a face needs at least 3 corners, got {line[:80]!r} (truncated file?)")
        try:
            for c in corners:
                parts = c.split(b"/")
                vi = int(parts[0])
                ti = int(parts[1]) if len(parts) > 1 and parts[1] else 0
                corner_v.append(vi - 1 if vi > 0 else nv + vi)
                corner_t.append(ti - 1 if ti > 0 else (nt + ti if ti < 0 else -1))
        except ValueError:
            raise InputError(f"{name}: line {lineno}: cannot parse face {line[:80].decode(errors='replace')!r}") from None
        offsets.append(len(corner_v))
        if current < 0:
            current = groups.setdefault("", len(groups))
        poly_group.append(current)
    pv = np.asarray(corner_v, dtype=np.int64)
    pt = np.asarray(corner_t, dtype=np.int64)
    if pv.size and (pv.min() < 0 or pv.max() >= nv):
        raise InputError(f"{name}: a face refers to vertex {int(pv.max() + 1 if pv.max() >= nv else pv.min() + 1)}, "
                         f"the file has {nv} vertices (truncated file?)")
    if pt.size and (pt.min() < -1 or pt.max() >= nt):
        raise InputError(f"{name}: a face refers to a texture coordinate outside the {nt} 'vt' lines")
    return ObjMesh(vertices=verts, uvs=uvs, polygon_offsets=np.asarray(offsets, dtype=np.int32),
                   polygon_vertices=pv.astype(np.int32), polygon_uvs=pt.astype(np.int32),
                   polygon_groups=np.asarray(poly_group, dtype=np.int32), groups=tuple(groups))


def read_obj(path: Path | str) -> ObjMesh:
    """Read and parse an OBJ file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{str(path)!r}: cannot read OBJ ({exc.strerror})") from exc
    return parse_obj(data, str(path))


def check_same_topology(data: bytes, name: str, reference: ObjMesh, reference_faces: bytes | None = None) -> np.ndarray:
    """(V, 3) vertices of OBJ text ``data`` after checking it has ``reference``'s vertex count and polygons.

    A file without faces (positions only) is accepted; one with faces must have the same polygons.
    ``reference_faces`` is the reference file's face section: equal bytes skip parsing the faces.
    """
    verts = read_vertices(data, name, expected=reference.vertices.shape[0])
    if b"\nf " not in data:
        return verts
    if reference_faces is not None and _face_section(data) == reference_faces:
        return verts
    other = parse_obj(data, name)
    if not (np.array_equal(other.polygon_offsets, reference.polygon_offsets)
            and np.array_equal(other.polygon_vertices, reference.polygon_vertices)):
        raise InputError(f"{name}: its {other.n_polygons} polygons differ from the neutral mesh's "
                         f"{reference.n_polygons} (a different topology or a truncated file)")
    return verts


def face_section(data: bytes) -> bytes:
    """Public alias of the face-section slice used by :func:`check_same_topology`."""
    return _face_section(data)


def fan_triangulate(offsets: np.ndarray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan-split polygons: corner ``(0, i, i + 1)`` for i in 1..n-2, keeping each polygon's winding.

    offsets: (P + 1,), corners: (N,) of any per-corner array. Returns (F, 3) corner positions (indices
    into ``corners``' axis, not values) and (F,) source polygon index per triangle.
    """
    sizes = np.diff(offsets).astype(np.int64)
    if sizes.size and sizes.min() < 3:
        raise InputError(f"polygon with {int(sizes.min())} corners cannot be triangulated")
    n_tris = sizes - 2
    poly = np.repeat(np.arange(sizes.size), n_tris)
    first_tri = np.concatenate([[0], np.cumsum(n_tris)[:-1]]) if sizes.size else np.zeros(0, np.int64)
    i = np.arange(poly.size) - first_tri[poly] + 1  # fan step within the polygon, 1..n-2
    base = offsets[:-1].astype(np.int64)[poly]
    tri_corners = np.stack([base, base + i, base + i + 1], axis=1)
    return tri_corners, poly


def write_ply(path: Path | str, vertices: np.ndarray, triangles: np.ndarray) -> Path:
    """Binary little-endian PLY of one mesh (float32 vertices (V, 3), int32 triangles (F, 3))."""
    v = np.ascontiguousarray(vertices, dtype="<f4")
    f = np.ascontiguousarray(triangles, dtype="<i4")
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n").encode()
    faces = np.empty(len(f), dtype=[("n", "u1"), ("idx", "<i4", (3,))])
    faces["n"] = 3
    faces["idx"] = f
    with atomic_path(Path(path)) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(header)
            fh.write(v.tobytes())
            fh.write(faces.tobytes())
    return Path(path)


def obj_face_text(polygon_offsets: np.ndarray, polygon_vertices: np.ndarray,
                  polygon_groups: list[str] | None = None) -> bytes:
    """The ``f`` lines (1-based, positions only) of an OBJ, with a ``g <name>`` line where the group changes.

    polygon_offsets: (P + 1,); polygon_vertices: (N,) 0-based corners; polygon_groups: P names or None.
    Computed once per topology and reused for every frame by :func:`write_obj`.
    """
    off = np.asarray(polygon_offsets, np.int64)
    tokens = (np.asarray(polygon_vertices, np.int64) + 1).astype(bytes).tolist()
    lines = []
    for p in range(off.shape[0] - 1):
        if polygon_groups is not None and (p == 0 or polygon_groups[p] != polygon_groups[p - 1]):
            lines.append(b"g " + polygon_groups[p].encode())
        lines.append(b"f " + b" ".join(tokens[off[p]:off[p + 1]]))
    return b"\n".join(lines) + b"\n"


def write_obj(path: Path | str, vertices: np.ndarray, face_text: bytes) -> Path:
    """One mesh as OBJ (``v`` lines in vertex order, then ``face_text`` from :func:`obj_face_text`), atomically.

    No ``vt``, ``vn`` or ``usemtl``: readers such as trimesh split vertices at UV seams and meshes at
    materials, so the file loads with exactly the rig's vertices in the rig's order (``g`` groups
    keep the part names without splitting). vertices: (V, 3) metres.
    """
    v = np.asarray(vertices, np.float64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"OBJ {str(path)!r}: vertices must be (V, 3), got {v.shape}")
    body = b"".join(b"v %.9g %.9g %.9g\n" % tuple(r) for r in v.tolist())
    with atomic_path(Path(path)) as tmp:
        tmp.write_bytes(b"# written by augment\n" + body + face_text)
    return Path(path)
