"""The quick preview raster and the vertex-trajectory plot (augment.commands.animate_preview)."""

from __future__ import annotations

import numpy as np
import pytest

from augment.errors import InputError
from augment.commands.animate_preview import plot_vertex, rasterize, vertex_index, write_preview


def test_rasterize_covers_the_triangle_area_and_keeps_the_nearest():
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0.5], [1, 0, 0.5], [0, 1, 0.5]], np.float32)
    tris = np.array([[0, 1, 2], [3, 4, 5]], np.int32)  # two counter-clockwise triangles, the second nearer
    colours = np.array([[1, 0, 0], [0, 1, 0]], np.float32)
    img = rasterize(verts, tris, colours, 64, (np.zeros(2, np.float32), np.ones(2, np.float32)))
    covered = (img.astype(int).sum(-1) > 3 * 0.12 * 255 + 3)
    side = 64 / 1.05  # the unit square spans size / 1.05 pixels
    assert covered.sum() == pytest.approx(0.5 * side * side, rel=0.08)
    lit = img[covered]
    assert (lit[:, 1] > 0).all() and (lit[:, 0] == 0).all()  # only the nearer (green) triangle shows
    flipped = rasterize(verts, tris[:, ::-1].copy(), colours, 64, (np.zeros(2, np.float32), np.ones(2, np.float32)))
    assert (flipped.astype(int).sum(-1) > 3 * 0.12 * 255 + 3).sum() == 0  # back faces are culled


def test_write_preview_mp4_and_plot(tmp_path, perf_dir):
    import imageio.v2 as imageio

    from augment.perf.livelink import import_take
    from augment.rig.resolve import resolve_rig

    rig = resolve_rig("builtin")
    take = import_take(perf_dir / "livelinkface-alexdjulin" / "facial.csv", rig, 30.0).window(300, 6)
    verts = rig.evaluate(None, take.weights)
    write_preview(tmp_path / "p.mp4", rig, verts, 30.0, size=128)
    frames = imageio.mimread(tmp_path / "p.mp4", format="FFMPEG")
    assert len(frames) == 6 and frames[0].shape[:2] == (128, 128) and frames[0].std() > 10
    lip = vertex_index(rig, "lower_lip")
    assert lip == int(rig.landmarks[57]) and vertex_index(rig, "12") == 12
    plot_vertex(tmp_path / "v.png", take.times, verts, lip, "lower_lip", [("input", take.times[::2], verts[::2])])
    assert (tmp_path / "v.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InputError, match="plot-vertex"):
        vertex_index(rig, str(rig.n_vertices))
    with pytest.raises(InputError, match="mp4 or .gif"):
        write_preview(tmp_path / "p.avi", rig, verts, 30.0)
