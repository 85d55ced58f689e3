#!/usr/bin/env python3
"""Open3D reference for the fit benchmark (tests/benches/fit.rs).

Reads the frames `cargo bench -p teleecho-tests --bench fit -- --dump DIR` wrote
(each tracked frame's cloud in the robot base frame, and the ICP source our tracker used
for it: the previous fit's shape in the model frame, its front vertices and the previous
robot_base_from_model) and, per frame, on one thread:

1. builds Open3D point clouds from the arrays (timed apart, as "load"),
2. estimates the cloud's normals on every point (KDTreeSearchParamHybrid with the radius
   of our local plane fit, 22 mm, and max_nn 40: our plane takes every neighbour within
   the radius, and on these 10 mm voxel clouds a point has a median of 24 and at most
   about 39, so 40 truncates none; the script prints how many it truncates),
3. runs point-to-plane `registration_icp` of the front vertices onto the cloud from the
   previous pose with our correspondence gate (25 mm) and our per-frame rigid iteration
   count (2: max_iteration=2 solves twice and matches three times, as our tracker does
   with its quality pass), and
4. again to convergence with Open3D's default criteria (relative fitness and RMSE 1e-6,
   at most 30 iterations), from the same start and normals.

Prints median and p99 of each part and of normals + ICP, the point counts, a one-core
check (process CPU time over wall time, thread count), how far Open3D's pose lands from
ours, and the ratio Open3D / ours of the medians (ours from the dump's index.json).

Usage: icp_reference.py DIR [--threads N] [--max-nn N] [--search hybrid|radius]
                          [--kernel l2|tukey] [--json-out F]
(bench/open3d/run.sh does the whole comparison.)
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path


def median_p99(values):
    """Median and 99th percentile, the same way as the Rust bench (nearest rank)."""
    s = sorted(values)
    at = lambda q: s[int(round((len(s) - 1) * q))]  # noqa: E731
    return at(0.5), at(0.99)


def threads_now():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("Threads:"):
                return int(line.split()[1])
    return -1


def thread_ticks():
    """CPU time of each thread of this process, clock ticks (utime + stime)."""
    out = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            out[int(tid)] = int(fields[11]) + int(fields[12])
        except OSError:
            pass
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dump", type=Path, help="directory written by the fit bench's --dump")
    ap.add_argument("--threads", type=int, default=1, help="threads Open3D may use (default 1)")
    ap.add_argument("--max-nn", type=int, default=40, help="normal estimation max_nn")
    ap.add_argument(
        "--search",
        choices=["hybrid", "radius"],
        default="hybrid",
        help="normal neighbourhoods: KDTreeSearchParamHybrid (radius, max_nn), or "
        "KDTreeSearchParamRadius (every neighbour within the radius, as ours)",
    )
    ap.add_argument(
        "--kernel",
        choices=["l2", "tukey"],
        default="l2",
        help="ICP robust kernel: Open3D's default L2, or Tukey (k = --tukey-k)",
    )
    ap.add_argument("--tukey-k", type=float, default=0.008, help="Tukey scale, metres")
    ap.add_argument("--json-out", type=Path, help="also write the figures here")
    args = ap.parse_args()

    # Threads. OMP_NUM_THREADS is read once, when an OpenMP runtime loads; but the PyPI
    # wheels of Open3D 0.20 link no OpenMP runtime: their parallel loops (normal
    # estimation among them) run on oneTBB, which no environment variable limits. oneTBB
    # sizes its thread pool once, from the CPU affinity mask at its first parallel call,
    # so the script narrows the mask to `--threads` CPUs, makes that first call, and
    # restores the mask: the pool stays at one thread (the caller), which the kernel may
    # then schedule on either core, like the Rust bench's single thread.
    os.environ["OMP_NUM_THREADS"] = str(args.threads)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    full_mask = os.sched_getaffinity(0)
    os.sched_setaffinity(0, set(sorted(full_mask)[: max(1, args.threads)]))
    import numpy as np
    import open3d as o3d

    reg = o3d.pipelines.registration
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)

    index = json.loads((args.dump / "index.json").read_text())
    tr = index["tracker"]
    radius, gate, iterations = tr["normal_radius_m"], tr["gate_m"], tr["rigid_iterations"]
    source_all = np.load(args.dump / "source.npy")
    front = np.load(args.dump / "front.npy").astype(bool)
    pose_before = np.load(args.dump / "pose_before.npy")
    pose_after = np.load(args.dump / "pose_after.npy")
    frames = index["frames"]
    clouds = [np.load(args.dump / f["cloud"]).astype(np.float64) for f in frames]
    sources = [np.ascontiguousarray(source_all[i][front[i]]) for i in range(len(frames))]

    if args.search == "hybrid":
        search = o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=args.max_nn)
    else:
        search = o3d.geometry.KDTreeSearchParamRadius(radius=radius)
    if args.kernel == "tukey":
        estimation = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=args.tukey_k))
    else:
        estimation = reg.TransformationEstimationPointToPlane()
    fixed = reg.ICPConvergenceCriteria(
        relative_fitness=0.0, relative_rmse=0.0, max_iteration=iterations
    )
    default = reg.ICPConvergenceCriteria()

    # One untimed warm-up frame (first-call allocations, page faults of the library).
    warm = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(clouds[0]))
    warm.estimate_normals(search)
    reg.registration_icp(
        o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sources[0])),
        warm, gate, pose_before[0], estimation, fixed,
    )
    os.sched_setaffinity(0, full_mask)
    thread_ticks_before = thread_ticks()

    t = {k: [] for k in ["load", "normals", "icp", "icp_conv"]}
    wall_total = cpu_total = 0.0
    results, results_conv = [], []
    perf, cpu = time.perf_counter, time.process_time
    for i in range(len(frames)):
        w0, c0 = perf(), cpu()
        target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(clouds[i]))
        source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sources[i]))
        w1 = perf()
        target.estimate_normals(search)
        w2 = perf()
        r = reg.registration_icp(source, target, gate, pose_before[i], estimation, fixed)
        w3 = perf()
        rc = reg.registration_icp(source, target, gate, pose_before[i], estimation, default)
        w4, c4 = perf(), cpu()
        wall_total += w4 - w0
        cpu_total += c4 - c0
        t["load"].append((w1 - w0) * 1e3)
        t["normals"].append((w2 - w1) * 1e3)
        t["icp"].append((w3 - w2) * 1e3)
        t["icp_conv"].append((w4 - w3) * 1e3)
        results.append(r)
        results_conv.append(rc)
    threads = threads_now()
    after = thread_ticks()
    main_tid = os.getpid()
    other_ticks = sum(v - thread_ticks_before.get(k, 0) for k, v in after.items() if k != main_tid)

    # Untimed diagnostics: normal neighbourhoods truncated by max_nn, iterations to
    # convergence (every 10th frame), and how far Open3D's pose is from ours.
    truncated = counted = 0
    counts = []
    for i in (0, len(frames) // 2, len(frames) - 1):
        tree = o3d.geometry.KDTreeFlann(
            o3d.geometry.PointCloud(o3d.utility.Vector3dVector(clouds[i]))
        )
        for p in clouds[i]:
            n, _, _ = tree.search_radius_vector_3d(p, radius)
            counts.append(n)
            truncated += args.search == "hybrid" and n > args.max_nn
            counted += 1
    conv_iters = []
    for i in range(0, len(frames), 10):
        target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(clouds[i]))
        target.estimate_normals(search)
        source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sources[i]))
        goal = results_conv[i].transformation
        for m in range(1, default.max_iteration + 1):
            c = reg.ICPConvergenceCriteria(max_iteration=m)
            got = reg.registration_icp(source, target, gate, pose_before[i], estimation, c)
            if np.array_equal(got.transformation, goal):
                conv_iters.append(m)
                break

    def pose_diff(a, b):
        d = np.linalg.inv(a) @ b
        angle = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
        # Translation of the model's centroid region: the model origin is on the torso.
        return np.linalg.norm(a[:3, 3] - b[:3, 3]) * 1e3, angle

    def summary(rs):
        dt, dr = zip(*(pose_diff(r.transformation, pose_after[i]) for i, r in enumerate(rs)))
        return {
            "fitness": float(np.median([r.fitness for r in rs])),
            "inlier_rmse_mm": float(np.median([r.inlier_rmse for r in rs]) * 1e3),
            "vs_ours_mm": median_p99(dt),
            "vs_ours_deg": median_p99(dr),
        }

    pts = [len(c) for c in clouds]
    src = [len(s) for s in sources]
    fig = {k: median_p99(v) for k, v in t.items()}
    fig["normals+icp"] = median_p99([a + b for a, b in zip(t["normals"], t["icp"])])
    fig["normals+icp_conv"] = median_p99([a + b for a, b in zip(t["normals"], t["icp_conv"])])
    fig["load+normals+icp"] = median_p99(
        [a + b + c for a, b, c in zip(t["load"], t["normals"], t["icp"])]
    )
    ours = index["ours"]
    out = {
        "open3d": o3d.__version__,
        "numpy": np.__version__,
        "python": sys.version.split()[0],
        "frames": len(frames),
        "cloud_points_median": median_p99(pts)[0],
        "source_points_median": median_p99(src)[0],
        "omp_threads": args.threads,
        "process_threads": threads,
        "cpu_over_wall": cpu_total / wall_total,
        "other_threads_cpu_s": other_ticks / os.sysconf("SC_CLK_TCK"),
        "timed_wall_s": wall_total,
        "kernel": args.kernel,
        "normal_radius_m": radius,
        "search": args.search,
        "max_nn": args.max_nn if args.search == "hybrid" else None,
        "neighbours_median_p99": median_p99(counts),
        "truncated_share": truncated / counted,
        "gate_m": gate,
        "iterations": iterations,
        "conv_iterations_median_max": (median_p99(conv_iters)[0], max(conv_iters)),
        "ms": fig,
        "fixed": summary(results),
        "converged": summary(results_conv),
        "ours": ours,
        "ratio_fixed_vs_update": fig["normals+icp"][0] / ours["update_median_ms"],
        "ratio_conv_vs_update": fig["normals+icp_conv"][0] / ours["update_median_ms"],
        "ratio_fixed_vs_rigid": fig["normals+icp"][0] / ours["rigid_only_median_ms"],
    }

    print(
        f"open3d {out['open3d']} (numpy {out['numpy']}, python {out['python']}): "
        f"{out['frames']} frames, {out['cloud_points_median']:.0f} cloud points, "
        f"{out['source_points_median']:.0f} source vertices (median)"
    )
    print(
        f"open3d threads: {args.threads} (affinity at oneTBB's start, OMP_NUM_THREADS), "
        f"{threads} process threads; over the timed sections ({wall_total:.2f} s) process CPU "
        f"time is {out['cpu_over_wall'] * 100:.0f} % of wall time, threads other than the "
        f"main one ran {out['other_threads_cpu_s']:.2f} s"
    )
    print(
        f"open3d normals: {args.search}, radius {radius * 1e3:.0f} mm"
        + (f", max_nn {args.max_nn}" if args.search == "hybrid" else "")
        + " "
        f"(neighbours median {out['neighbours_median_p99'][0]}, p99 "
        f"{out['neighbours_median_p99'][1]}; {out['truncated_share'] * 100:.2f} % truncated); "
        f"ICP point-to-plane, {args.kernel}, gate {gate * 1e3:.0f} mm"
    )
    for name, key in [
        ("numpy -> PointCloud (load)", "load"),
        ("estimate_normals", "normals"),
        (f"registration_icp, {iterations} iterations", "icp"),
        ("registration_icp, to convergence", "icp_conv"),
        (f"normals + ICP ({iterations} iterations)", "normals+icp"),
        ("normals + ICP to convergence", "normals+icp_conv"),
        (f"load + normals + ICP ({iterations} iterations)", "load+normals+icp"),
    ]:
        m, p = fig[key]
        print(f"open3d {name}: {m:.2f} ms median, {p:.2f} ms p99")
    ci = out["conv_iterations_median_max"]
    print(f"open3d to convergence: {ci[0]} iterations median, {ci[1]} max (every 10th frame)")
    for label, key in [(f"{iterations} iterations", "fixed"), ("converged", "converged")]:
        s = out[key]
        print(
            f"open3d pose ({label}) vs ours after the update: {s['vs_ours_mm'][0]:.2f} mm / "
            f"{s['vs_ours_deg'][0]:.3f} deg median ({s['vs_ours_mm'][1]:.2f} mm / "
            f"{s['vs_ours_deg'][1]:.3f} deg p99); fitness {s['fitness']:.3f}, inlier RMSE "
            f"{s['inlier_rmse_mm']:.2f} mm"
        )
    print(
        f"ours: update {ours['update_median_ms']:.2f} ms median, {ours['update_p99_ms']:.2f} ms "
        f"p99; rigid only {ours['rigid_only_median_ms']:.2f} ms median, "
        f"{ours['rigid_only_p99_ms']:.2f} ms p99"
    )
    print(
        f"ratio Open3D / ours (medians): normals + ICP ({iterations} it.) / our update "
        f"{out['ratio_fixed_vs_update']:.2f}x; normals + ICP to convergence / our update "
        f"{out['ratio_conv_vs_update']:.2f}x; normals + ICP ({iterations} it.) / our rigid only "
        f"{out['ratio_fixed_vs_rigid']:.2f}x"
    )
    if args.json_out:
        args.json_out.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
