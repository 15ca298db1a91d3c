#!/usr/bin/env python3
"""Times Open3D's and small_gicp's registration on the clouds the perception bench wrote.

The same task as `register_12k_to_20k/all_three` in skills/benches/perception.rs: a 12k-point
partial scan registered to a 20k-point model whose normals come from the mesh, from an 8° / 7 cm
error. Timed per library: scan voxel downsampling (2 cm), scan normals or covariances (10
neighbours), registration. The model side (its normals, covariances, kd-tree) is prepared once,
outside the timing, as ours is. Prints median and best wall time over the runs and the pose
error against the truth, in the model frame as the Rust bench reports it.

Run through `scripts/bench-baselines`, which prepares the environment and the clouds.
"""

import sys
import time
from pathlib import Path

import numpy as np


def load(directory):
    d = Path(directory)
    model = np.loadtxt(d / "model.txt")
    scan = np.loadtxt(d / "scan.txt")
    initial = np.loadtxt(d / "initial.txt")
    truth = np.loadtxt(d / "truth.txt")
    return model, scan, initial, truth


def error(estimate, truth):
    """Rotation (degrees) and translation (mm) of estimate · truth⁻¹."""
    d = estimate @ np.linalg.inv(truth)
    cos = np.clip((np.trace(d[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return np.degrees(np.arccos(cos)), np.linalg.norm(d[:3, 3]) * 1e3


def timed(f, runs):
    times, result = [], None
    f()  # warm-up
    for _ in range(runs):
        t0 = time.perf_counter()
        result = f()
        times.append(time.perf_counter() - t0)
    return np.median(times) * 1e3, min(times) * 1e3, result


def open3d_point_to_plane(model, scan, initial, runs, threads):
    import open3d as o3d

    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(model[:, :3]))
    target.normals = o3d.utility.Vector3dVector(model[:, 3:6])
    source_raw = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan))
    reg = o3d.pipelines.registration
    criteria = reg.ICPConvergenceCriteria(relative_fitness=1e-6, relative_rmse=1e-6, max_iteration=30)

    def run():
        source = source_raw.voxel_down_sample(0.02)
        source.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(10))
        source.orient_normals_towards_camera_location(np.zeros(3))
        return reg.registration_icp(
            source, target, 0.1, initial, reg.TransformationEstimationPointToPlane(), criteria
        )

    med, best, r = timed(run, runs)
    return med, best, np.asarray(r.transformation), f"fitness {r.fitness:.3f}"


def small_gicp_gicp(model, scan, initial, runs, threads):
    import small_gicp

    target = small_gicp.PointCloud(model[:, :3])
    target_tree = small_gicp.KdTree(target, num_threads=threads)
    small_gicp.estimate_covariances(target, target_tree, num_neighbors=10, num_threads=threads)

    def run():
        source, _ = small_gicp.preprocess_points(
            scan, downsampling_resolution=0.02, num_neighbors=10, num_threads=threads
        )
        return small_gicp.align(
            target,
            source,
            target_tree,
            initial,
            registration_type="GICP",
            max_correspondence_distance=0.1,
            num_threads=threads,
        )

    med, best, r = timed(run, runs)
    return med, best, np.asarray(r.T_target_source), f"{r.iterations} iterations, {r.num_inliers} inliers"


def main():
    directory = sys.argv[1] if len(sys.argv) > 1 else "target/tmp/perception-bench"
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 50
    threads = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    model, scan, initial, truth = load(directory)
    deg0, mm0 = error(initial, truth)
    print(f"clouds: model {len(model)} points, scan {len(scan)} points; initial error {deg0:.1f}° {mm0:.0f} mm")
    for name, f in [("open3d 0.20 point-to-plane", open3d_point_to_plane), ("small_gicp GICP", small_gicp_gicp)]:
        med, best, t, note = f(model, scan, initial, runs, threads)
        deg, mm = error(t, truth)
        print(f"{name}: median {med:.2f} ms, best {best:.2f} ms over {runs} runs ({threads} threads); "
              f"error {deg:.4f}° {mm:.2f} mm; {note}")


if __name__ == "__main__":
    main()
