#!/usr/bin/python3
"""The tile rate (issue 21): `python3 -m pointfan.distributed fans` against `pointfan fans` on
the same points, in one run.

    bench/distributed/run.py BUILD_DIR [--sizes 170000:8,1000000:8] [--workers 2]
        [--memory-limit 4GiB] [--rounds 3] [--data-dir /tmp/pf-tiles] [--out FILE.json]

For each size N:T, bunny00.off (CGAL's demo data, unpacked by scripts/setup) is sampled by
`pointfan sample` (fixed seed) to N points, which run in T tiles. One LocalCluster of --workers
processes, one thread each, is started once (as on a cluster, where the workers are started
before the jobs; its start is reported apart). Then --rounds times, alternating on the same
file:

  - `pointfan --threads 1 fans` (the rate of one core: its JSON's seconds.total, reading and
    writing included);
  - `pointfan fans` on all cores (the single-machine time: the process's wall time);
  - the tiled fans on the cluster (pointfan.distributed.run with the running client: the wall
    time of the whole job, from reading the header to the renamed output and its JSON index).

Reported per size, as medians over the rounds:
  (a) `tile_rate_ratio`: the tile stage's worker-seconds per point (the index's
      stages.tiles.task_seconds_sum / points) over `pointfan --threads 1 fans`' seconds per
      point (issue 21 wants at most 1.5);
  (a'') `tile_rate_ratio_side_by_side`: the same against --workers one-thread processes run at
      once (their mean wall time), the concurrency of the tile stage: on a shared Linux
      machine the scheduler's autogroups give a session a share of the cores, so the two
      workers of one job get together about what one process gets alone, and (a) then counts
      the machine's load twice;
  (a') `tile_cpu_ratio`: the same in CPU seconds (the tile tasks' process_time against the
      one-thread process's user + system time), which a shared machine's load leaves alone;
  (b) `wall_ratio`: the tiled wall time over the single-machine wall time (at most 2 for
      170,000 points in 8 tiles on 2 workers);
  with every round's figures, the stages' seconds and worker-seconds, the tiles' own stages
  (gather, the C++ call by its parts, results) and the equality of the outputs: triangles (as
  vertex sets) and normals (cosine > 0.999) in common with the single-machine output (fans). With --ops also normals, smooth (the CLI's defaults:
10 iterations; both sides on the sample's positions only, see without_normals) and reduce (keep 0.1) against their commands, the rate figures only (their
outputs are checked by tests/python/test_distributed.py); --other-ops runs further operators on
--other-sizes only (scripts/bench tiles: normals, smooth and reduce on 170,000 points in 8
tiles), --runs single further runs (scripts/bench tiles: smoothing on 4 x 10^6 points in 4 tiles,
whose halo of 2 x iterations ring hops is a smaller part of a tile of 10^6 own points). Once, at
the end, the whole command line `python3 -m pointfan.distributed` (LocalCluster start
included) on the first size. JSON on --out, a summary on stdout.
"""

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
#: A normal counts as equal when its cosine to the single-machine one exceeds this (as in
#: tests/python/test_distributed.py).
SAME_NORMAL_COSINE = 0.999


def sample(pointfan_bin, mesh, points, path):
    if not os.path.exists(path):
        subprocess.run([pointfan_bin, "--quiet", "sample", mesh, "--points", str(points),
                        "--out", path], check=True, stdout=subprocess.DEVNULL)


def without_normals(path, out):
    """A copy of the sample without its normals: the input of both sides of the smoothing
    comparison. `pointfan smooth` refits the normals of an input that has them (a second
    neighbourhood computation on the smoothed positions), the tiled smoothing writes positions
    only, so on the sample itself the single machine would be charged for work the tiles skip."""
    import pointfan

    if not os.path.exists(out):
        pointfan.write(out, pointfan.Cloud(pointfan.read(path).positions))
    return out


def children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


#: The single-machine command of each operator, with the options the tiled run gets too.
# The tiles make the paper's fans (every distinct fan triangle): the single machine too.
SINGLE_OPTIONS = {"fans": ["--triangles", "all"], "normals": [], "smooth": [],
                  "reduce": ["--keep", "0.1"]}
TILED_OPTIONS = {"fans": {}, "normals": {}, "smooth": {}, "reduce": {"keep": 0.1}}


def single(pointfan_bin, path, out, threads, op="fans"):
    """(wall seconds, CPU seconds, the JSON of `pointfan [--threads N] OP`)."""
    figures = out + ".json"
    command = [pointfan_bin, "--quiet", "--json", figures]
    if threads:
        command += ["--threads", str(threads)]
    command += [op, path, "--out", out] + SINGLE_OPTIONS[op]
    start, cpu = time.perf_counter(), children_cpu()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    wall, cpu = time.perf_counter() - start, children_cpu() - cpu
    with open(figures) as f:
        return wall, cpu, json.load(f)


def single_pair(pointfan_bin, path, out, op, workers):
    """Mean wall seconds of `workers` one-thread `pointfan OP` processes run at once on the
    same file: the one-thread rate under the concurrency of the tile stage, whose workers run
    side by side (on a shared Linux machine the scheduler's autogroups give a session a share
    of the cores, so two workers of one job get about what one process gets alone)."""
    procs, start = [], time.perf_counter()
    for w in range(workers):
        procs.append(subprocess.Popen(
            [pointfan_bin, "--quiet", "--threads", "1", op, path, "--out", f"{out}.{w}.ply"]
            + SINGLE_OPTIONS[op], stdout=subprocess.DEVNULL))
    ends = []
    for p in procs:
        p.wait()
        ends.append(time.perf_counter() - start)
        if p.returncode:
            raise subprocess.CalledProcessError(p.returncode, p.args)
    for w in range(workers):
        os.remove(f"{out}.{w}.ply")
    return statistics.mean(ends)


def agreement(single_out, tiled_out):
    """Shares of the single-machine triangles and normals the tiled output has too."""
    import numpy as np

    import pointfan

    a, b = pointfan.read_mesh(single_out), pointfan.read_mesh(tiled_out)
    n = len(a.vertices)

    def keys(faces):
        rows = np.sort(np.asarray(faces, dtype=np.int64), axis=1)
        return np.unique((rows[:, 0] * n + rows[:, 1]) * n + rows[:, 2])

    ka, kb = keys(a.faces), keys(b.faces)
    common = len(np.intersect1d(ka, kb, assume_unique=True))
    cosine = np.einsum("ij,ij->i", a.vertices.normals, b.vertices.normals)
    return {"triangles_single": int(len(ka)), "triangles_tiled": int(len(kb)),
            "triangles_common_share": common / max(1, len(ka), len(kb)),
            "normals_equal_share": float(np.count_nonzero(cosine > SAME_NORMAL_COSINE) / n),
            "positions_equal": bool(np.array_equal(a.vertices.positions,
                                                   b.vertices.positions))}


def median_dict(dicts):
    keys = sorted({k for d in dicts for k in d})
    return {k: statistics.median(d.get(k, 0.0) for d in dicts) for k in keys}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("build", help="build folder (apps/pointfan/pointfan, python/)")
    parser.add_argument("--sizes", default="170000:8,1000000:8",
                        help="points:tiles, comma separated (default 170000:8,1000000:8)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--memory-limit", default="4GiB")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--data-dir", default=os.path.join(tempfile.gettempdir(), "pf-tiles"))
    parser.add_argument("--mesh", default=os.path.join(ROOT, "data", "meshes", "bunny00.off"))
    parser.add_argument("--ops", default="fans",
                        help="operators, comma separated (fans, normals, smooth, reduce; the "
                        "acceptance figures are those of fans)")
    parser.add_argument("--other-ops", default="",
                        help="operators run on --other-sizes only, comma separated (for example "
                        "normals,smooth,reduce: every operator's tile rate, at one size)")
    parser.add_argument("--other-sizes", default="170000:8",
                        help="points:tiles of --other-ops (default 170000:8)")
    parser.add_argument("--runs", default="",
                        help="further runs, comma separated, each OP@POINTS:TILES (for example "
                        "smooth@4000000:4: smoothing in tiles of 10^6 own points, as the "
                        "distributed bench's)")
    parser.add_argument("--out", help="JSON file")
    args = parser.parse_args()

    build = os.path.abspath(args.build)
    pointfan_bin = os.path.join(build, "apps", "pointfan", "pointfan")
    sys.path.insert(0, os.path.join(build, "python"))
    # One allocator on both sides: the workers' module allocates with glibc malloc, so the
    # `pointfan` processes run without the programs' huge-page hint too (apps/pointfan/huge_pages.cpp).
    os.environ["POINTFAN_ALLOCATOR"] = "system"
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [os.path.join(build, "python")] + [p for p in os.environ.get("PYTHONPATH", "").split(
            os.pathsep) if p])
    from distributed import Client, LocalCluster

    from pointfan import distributed, machine

    # And one malloc setting on both sides: the driver starts its workers keeping the memory a
    # tile frees (pointfan.machine.KEEP_FREED_MEMORY, which replaces Dask's aggressive trimming),
    # so the `pointfan` processes run with the same glibc settings (read at their start).
    os.environ.update(machine.KEEP_FREED_MEMORY)

    os.makedirs(args.data_dir, exist_ok=True)
    sizes = [tuple(int(x) for x in s.split(":")) for s in args.sizes.split(",")]
    start = time.perf_counter()
    with machine.workers_keeping_freed_memory():
        cluster = LocalCluster(n_workers=args.workers, processes=True, threads_per_worker=1,
                               memory_limit=args.memory_limit, dashboard_address=None)
    client = Client(cluster)
    cluster_start = time.perf_counter() - start
    results = []
    try:
        other_sizes = [tuple(int(x) for x in s.split(":")) for s in args.other_sizes.split(",")]
        runs = [(op, size) for op in args.ops.split(",") for size in sizes]
        runs += [(op, size) for op in args.other_ops.split(",") if op for size in other_sizes]
        for run in filter(None, args.runs.split(",")):
            op, _, size = run.partition("@")
            runs.append((op, tuple(int(x) for x in size.split(":"))))
        for op, (points, tiles) in runs:
            path = os.path.join(args.data_dir, f"bunny-{points}.ply")
            sample(pointfan_bin, args.mesh, points, path)
            if op == "smooth":
                path = without_normals(path, os.path.join(args.data_dir,
                                                          f"bunny-{points}-positions.ply"))
            single_out = os.path.join(args.data_dir, f"single-{op}-{points}.ply")
            tiled_out = os.path.join(args.data_dir, f"tiled-{op}-{points}.ply")
            rounds = []
            for r in range(args.rounds):
                wall1, cpu1, one = single(pointfan_bin, path, single_out, 1, op)
                wall_all, _, _ = single(pointfan_bin, path, single_out, 0, op)
                pair = single_pair(pointfan_bin, path, single_out, op, args.workers)
                t0 = time.perf_counter()
                index = distributed.run(op, path, tiled_out, client=client,
                                        tile_points=math.ceil(points / tiles),
                                        work_dir=args.data_dir, **TILED_OPTIONS[op])
                tiled_wall = time.perf_counter() - t0
                stage = index["stages"]["tiles"]
                rounds.append({
                    "single_threads1_seconds": one["seconds"]["total"],
                    "single_threads1_wall": wall1,
                    "single_threads1_cpu_seconds": cpu1,
                    # Absent from drivers before issue 21 (a run of an older build): NaN.
                    "tile_task_cpu_seconds": stage.get("task_cpu_seconds_sum", math.nan),
                    "single_threads1_stages": one["seconds"],
                    "single_wall": wall_all,
                    "tiled_wall": tiled_wall,
                    "tiled_seconds": index["seconds"],
                    "tiled_task_seconds": {k: v["task_seconds_sum"]
                                           for k, v in index["stages"].items()},
                    "tile_task_seconds_per_point": stage["task_seconds_sum"] / points,
                    "single_threads1_seconds_per_point": one["seconds"]["total"] / points,
                    "single_threads1_side_by_side_wall": pair,
                    "tile_cpp_seconds": median_dict([t["cpp_seconds"] for t in index["tiles"]]),
                    "tile_python_seconds": median_dict([t.get("python_seconds", {})
                                                        for t in index["tiles"]]),
                    "tile_seconds_median": statistics.median(t["seconds"]
                                                             for t in index["tiles"]),
                    "tiles": len(index["tiles"]),
                    "own_points_median": statistics.median(t["own"] for t in index["tiles"]),
                    "halo_points_median": statistics.median(t["halo_points"]
                                                            for t in index["tiles"]),
                    "tile_threads": index.get("tile_threads"),
                })
                print(f"{op}, {points} points, round {r + 1}: threads-1 {one['seconds']['total']:.3f} s,"
                      f" single {wall_all:.3f} s, tiled {tiled_wall:.3f} s (tile stage "
                      f"{stage['task_seconds_sum']:.3f} worker-s)", file=sys.stderr)
            check = agreement(single_out, tiled_out) if op == "fans" else None
            med = lambda key: statistics.median(r[key] for r in rounds)
            results.append({
                "op": op, "points": points, "tiles": tiles, "workers": args.workers, "rounds": rounds,
                "tile_seconds_per_point": med("tile_task_seconds_per_point"),
                "single_threads1_seconds_per_point": med("single_threads1_seconds_per_point"),
                "tile_rate_ratio": statistics.median(
                    r["tile_task_seconds_per_point"] / r["single_threads1_seconds_per_point"]
                    for r in rounds),
                # Against one-thread processes run side by side as the workers do (the
                # process wall time, start and writing included).
                "tile_rate_ratio_side_by_side": statistics.median(
                    r["tile_task_seconds_per_point"] * points / r["single_threads1_side_by_side_wall"]
                    for r in rounds),
                # The same in CPU seconds (the tile tasks' against the whole one-thread
                # process's): what the work costs when the machine is shared.
                "tile_cpu_ratio": statistics.median(
                    r["tile_task_cpu_seconds"] / r["single_threads1_cpu_seconds"]
                    for r in rounds),
                "single_wall": med("single_wall"), "tiled_wall": med("tiled_wall"),
                "wall_ratio": statistics.median(r["tiled_wall"] / r["single_wall"]
                                                for r in rounds),
                "tiled_seconds": median_dict([r["tiled_seconds"] for r in rounds]),
                "tiled_task_seconds": median_dict([r["tiled_task_seconds"] for r in rounds]),
                "single_threads1_stages": median_dict([r["single_threads1_stages"]
                                                       for r in rounds]),
                "tile_cpp_seconds": median_dict([r["tile_cpp_seconds"] for r in rounds]),
                "tile_python_seconds": median_dict([r["tile_python_seconds"] for r in rounds]),
                "agreement": check,
            })
            for name in (single_out, tiled_out, single_out + ".json",
                         os.path.splitext(tiled_out)[0] + ".json"):
                if os.path.exists(name):
                    os.remove(name)
    finally:
        client.close()
        cluster.close()

    # The whole command line once, LocalCluster start included.
    points, tiles = sizes[0]
    path = os.path.join(args.data_dir, f"bunny-{points}.ply")
    out = os.path.join(args.data_dir, f"cli-{points}.ply")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pointfan.distributed", "fans", path, "--out", out,
                    "--workers", str(args.workers), "--memory-limit", args.memory_limit,
                    "--tile-points", str(math.ceil(points / tiles)), "--quiet"], check=True)
    cli_wall = time.perf_counter() - t0
    for name in (out, os.path.splitext(out)[0] + ".json"):
        if os.path.exists(name):
            os.remove(name)

    report = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                          "load_average": os.getloadavg()},
              "allocator": "system (pointfan processes and workers alike)",
              "malloc": machine.KEEP_FREED_MEMORY,
              "smooth_input": "positions only (without_normals)",
              "cluster_start_seconds": cluster_start,
              "cli": {"points": points, "tiles": tiles, "wall": cli_wall},
              "sizes": results}
    for r in results:
        print(f"{r['op']}: {r['points']} points in {r['tiles']} tiles on {r['workers']} workers: "
              f"(a) tile stage {r['tile_seconds_per_point']:.3g} worker-s/point, pointfan "
              f"--threads 1 {r['op']} {r['single_threads1_seconds_per_point']:.3g} s/point: ratio "
              f"{r['tile_rate_ratio']:.2f} (against {r['workers']} one-thread processes side by "
              f"side: {r['tile_rate_ratio_side_by_side']:.2f}; CPU seconds: "
              f"{r['tile_cpu_ratio']:.2f}); (b) tiled {r['tiled_wall']:.2f} s, single "
              f"{r['single_wall']:.2f} s: ratio {r['wall_ratio']:.2f}" + (
                  f"; triangles in common {r['agreement']['triangles_common_share']:.5f}, "
                  f"normals equal {r['agreement']['normals_equal_share']:.5f}"
                  if r["agreement"] else ""))
    print(f"the command line (LocalCluster start included), fans, {points} points: "
          f"{cli_wall:.2f} s")
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
