"""DracoPy side of the teleecho-cloud interop test (dataplane/cloud/tests/dracopy_interop.rs).

  probe                         exit 0 if DracoPy and numpy import, print their versions
  check-decode DIR              decode DIR/cloud.drc with DracoPy and compare with
                                DIR/points.f32 (raw little-endian f32 x3), DIR/colours.rgb
                                (u8 x3) and DIR/params.json {"step_m", "order_preserved"}
  encode DIR BITS ORDER         write a cloud encoded by DracoPy to DIR/cloud.drc, the originals
                                to DIR/points.f32 and DIR/colours.rgb, and DIR/params.json
                                (ORDER is "ordered" for preserve_order=True, else "kdtree")

Prints one JSON line with the result; exits 1 on a failed check.
"""

import json
import sys
from pathlib import Path


def probe():
    import DracoPy  # noqa: F401
    import numpy

    from importlib.metadata import version

    print(json.dumps({"dracopy": version("DracoPy"), "numpy": numpy.__version__}))


def check_decode(out: Path):
    import DracoPy
    import numpy as np

    params = json.loads((out / "params.json").read_text())
    step = float(params["step_m"])
    original = np.fromfile(out / "points.f32", dtype="<f4").reshape(-1, 3).astype(np.float64)
    colours = np.fromfile(out / "colours.rgb", dtype=np.uint8).reshape(-1, 3)
    cloud = DracoPy.decode((out / "cloud.drc").read_bytes())
    if not isinstance(cloud, DracoPy.DracoPointCloud):
        fail(f"decoded a {type(cloud).__name__}, expected a point cloud")
    points = np.asarray(cloud.points, dtype=np.float64)
    if points.shape != original.shape:
        fail(f"shape {points.shape} != {original.shape}")
    # Sequential coder: point i decodes to index i, each axis within half a step.
    axis_err = np.abs(points - original).max(axis=0)
    bound = step / 2 + 1e-6
    if not params["order_preserved"]:
        fail("this check needs an order-preserving stream")
    if (axis_err > bound).any():
        fail(f"per-axis max error {axis_err.tolist()} exceeds {bound}")
    got_colours = cloud.colors
    if got_colours is None:
        fail("no colours decoded")
    got_colours = np.asarray(got_colours)[:, :3]
    if not np.array_equal(got_colours, colours):
        fail(f"{int((got_colours != colours).any(axis=1).sum())} colours differ")
    print(json.dumps({"ok": True, "points": len(points), "max_axis_error_m": axis_err.max(), "bound_m": bound}))


def encode(out: Path, bits: int, order: str):
    import DracoPy
    import numpy as np

    rng = np.random.default_rng(7)
    rows, cols = 100, 120
    u, v = np.meshgrid(np.linspace(-0.2, 0.2, rows), np.linspace(0.2, 2.9, cols), indexing="ij")
    r = 0.15 + rng.uniform(-0.0005, 0.0005, size=u.shape)
    points = np.stack([0.8 + u, r * np.cos(v), 0.3 + r * np.sin(v)], axis=-1).reshape(-1, 3).astype("<f4")
    colours = rng.integers(0, 256, size=(len(points), 3), dtype=np.uint8)
    preserve = order == "ordered"
    buf = DracoPy.encode(points, quantization_bits=bits, compression_level=7, preserve_order=preserve, colors=colours)
    # Draco's step: the bounding cube's largest side (computed in f32) over 2^bits - 1.
    extent = float((points.max(axis=0) - points.min(axis=0)).max())
    step = extent / (2**bits - 1)
    (out / "cloud.drc").write_bytes(buf)
    points.tofile(out / "points.f32")
    colours.tofile(out / "colours.rgb")
    (out / "params.json").write_text(json.dumps({"step_m": step, "bits": bits, "order_preserved": preserve}))
    print(json.dumps({"ok": True, "points": len(points), "bytes": len(buf), "step_m": step}))


def fail(message: str):
    print(json.dumps({"ok": False, "error": message}))
    sys.exit(1)


def main(argv):
    if argv[:1] == ["probe"]:
        probe()
    elif argv[:1] == ["check-decode"] and len(argv) == 2:
        check_decode(Path(argv[1]))
    elif argv[:1] == ["encode"] and len(argv) == 4:
        encode(Path(argv[1]), int(argv[2]), argv[3])
    else:
        print(__doc__, file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
