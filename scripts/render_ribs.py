#!/usr/bin/env python3
"""Render ribbed-tape STL files (as written by the `write_design_stls` test,
coordinates in mm) to small shaded PNGs for docs/ribbed-tape.md.

    cargo test --release --test geometry_ribbed -- --ignored write_design_stls
    python3 scripts/render_ribs.py target/ribbed-stl docs/img

Reads binary or ASCII STL with numpy only; draws with matplotlib (Agg).
"""
import struct
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402


def read_stl(path):
    data = Path(path).read_bytes()
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * n == len(data):
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n, offset=84)
            return rec["v"].astype(float)
    verts = [list(map(float, l.split()[1:4])) for l in data.decode().splitlines() if l.strip().startswith("vertex")]
    return np.array(verts, dtype=float).reshape(-1, 3, 3)


def render(stl, png, title):
    tri = read_stl(stl)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n[n[:, 2] < 0] *= -1
    light = np.array([-0.5, -0.7, 1.0])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(n @ light, 0, 1)
    z = tri[:, :, 2].mean(axis=1)
    zmax = max(z.max(), 1e-9)
    rgb = plt.get_cmap("viridis")(z / 20.0)[:, :3] * shade[:, None]

    fig = plt.figure(figsize=(7.0, 3.0), dpi=90)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.add_collection3d(Poly3DCollection(tri, facecolors=rgb, edgecolors="none", linewidths=0))
    lo, hi = tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(0, 20)
    ax.set_zticks([0, 10, 20])
    ax.set_box_aspect((1, 1, 0.25))  # z exaggerated 2.5x (true: 0.1)
    ax.view_init(elev=35, azim=-60)
    ax.set_xlabel("x (along) mm", fontsize=7, labelpad=-4)
    ax.set_ylabel("y (across) mm", fontsize=7, labelpad=-4)
    ax.set_zlabel("z mm", fontsize=7, labelpad=-6)
    ax.tick_params(labelsize=6, pad=-2)

    # top view: the 1.2 mm pleats are too low to see in 3D next to 10-18 mm lamellae
    top = fig.add_subplot(1, 2, 2)
    pts = tri.reshape(-1, 3)
    idx = np.arange(len(pts)).reshape(-1, 3)
    pc = top.tripcolor(pts[:, 0], pts[:, 1], idx, facecolors=z, cmap="viridis", vmin=0, vmax=20, rasterized=True)
    top.set_aspect("equal")
    top.set_xlabel("x (along) mm", fontsize=7)
    top.set_ylabel("y (across) mm", fontsize=7)
    top.tick_params(labelsize=6)
    cb = fig.colorbar(pc, ax=top, shrink=0.85)
    cb.set_label("height mm", fontsize=7)
    cb.ax.tick_params(labelsize=6)
    fig.suptitle(f"{title}; highest facet {zmax:.1f} mm", fontsize=8)
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.14, top=0.9, wspace=0.05)
    fig.savefig(png, dpi=90)
    plt.close(fig)


def main():
    src = Path(sys.argv[1] if len(sys.argv) > 1 else "target/ribbed-stl")
    dst = Path(sys.argv[2] if len(sys.argv) > 2 else "docs/img")
    dst.mkdir(parents=True, exist_ok=True)
    files = sorted(src.glob("ribs_*.stl"))
    if not files:
        sys.exit(f"no ribs_*.stl in {src}; run the write_design_stls test first")
    for f in files:
        # ribs_A{a}_B{b}_C{c}.stl
        a, b, c = (p[1:] for p in f.stem.split("_")[1:4])
        title = f"A={a} pleats, B={b} mm depth, C={c} lamellae"
        out = dst / (f.stem + ".png")
        render(f, out, title)
        print(out, out.stat().st_size // 1024, "KB")


if __name__ == "__main__":
    main()
