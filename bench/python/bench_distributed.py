#!/usr/bin/python3
"""Benchmark of `python3 -m pointfan.distributed fans` on generated terrains (issue 11).

For each size: generates the cloud with scripts/generate_cloud.py (fixed seed; kept in
--data-dir and reused), runs the tiled fans on a LocalCluster of --workers processes with
--memory-limit each, and reports total time, peak memory per worker, time per tile and the
scheduler overhead per task (wall time x workers - task time, per task) from the run's JSON
index. Ends with a table of the expected time for 10^9 points on 8, 32 and 128 workers from the
largest run's per-point tile cost and per-task overhead (assumptions printed with it).

    PYTHONPATH=build/release/python /usr/bin/python3 bench/python/bench_distributed.py \
        --sizes 10000000,100000000 --data-dir /tmp/pf-bench --json out/bench/distributed.json
"""

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def run_size(points, args):
    data = os.path.join(args.data_dir, f"terrain-{points}.ply")
    if not os.path.exists(data):
        start = time.perf_counter()
        subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "generate_cloud.py"),
                        "--points", str(points), "--out", data], check=True)
        print(f"generated {data} in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    out = os.path.join(args.data_dir, f"fans-{points}.ply")
    index_path = os.path.join(args.data_dir, f"fans-{points}.json")
    command = [sys.executable, "-m", "pointfan.distributed", "fans", data, "--out", out,
               "--workers", str(args.workers), "--memory-limit", args.memory_limit,
               "--tile-points", str(args.tile_points), "--work-dir", args.data_dir,
               "--index", index_path, "--quiet"]
    print(" ".join(command), file=sys.stderr)
    subprocess.run(command, check=True)
    with open(index_path) as f:
        index = json.load(f)
    if not args.keep_output:
        os.remove(out)
    return index


def summarise(index):
    tiles = index["tiles"]
    per_tile = sorted(t["seconds"] for t in tiles)
    stages = index["stages"]
    overhead = {name: s["overhead_per_task"] for name, s in stages.items()}
    tasks = sum(s["tasks"] for s in stages.values())
    return {
        "points": index["points"], "tiles": len(tiles), "triangles": index.get("triangles"),
        "total_s": index["seconds"]["total"], "seconds": index["seconds"],
        "tile_s_median": per_tile[len(per_tile) // 2], "tile_s_max": per_tile[-1],
        "tile_points_mean": sum(t["own"] + t["halo_points"] for t in tiles) / len(tiles),
        "peak_rss_gib_per_worker": {k: v / 2 ** 30 for k, v in
                                    index["peak_rss_per_worker"].items()},
        "overhead_per_task_s": overhead, "tasks": tasks,
        # Worker-seconds per input point over all stages (tasks only).
        "task_seconds_per_point": sum(s["task_seconds_sum"] for s in stages.values()) /
                                  index["points"],
        "halo": index["halo"], "workers": index["workers"],
    }


def extrapolate(summary, tile_points, points=10 ** 9, workers=(8, 32, 128)):
    rows = []
    for w in workers:
        tasks = summary["tasks"] / summary["points"] * points
        mean_overhead = sum(summary["overhead_per_task_s"].values()) / max(
            1, len(summary["overhead_per_task_s"]))
        compute = summary["task_seconds_per_point"] * points / w
        overhead = tasks * mean_overhead / w
        rows.append((w, compute, overhead, compute + overhead))
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", default="10000000,100000000")
    parser.add_argument("--data-dir", default="/tmp/pf-bench")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--memory-limit", default="4GiB")
    parser.add_argument("--tile-points", type=int, default=1_000_000)
    parser.add_argument("--keep-output", action="store_true")
    parser.add_argument("--json", help="write the summaries here")
    args = parser.parse_args()
    os.makedirs(args.data_dir, exist_ok=True)
    summaries = []
    for size in (int(s) for s in args.sizes.split(",")):
        summary = summarise(run_size(size, args))
        summaries.append(summary)
        print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summaries, f, indent=1)
    largest = summaries[-1]
    print("\nExpected time for 10^9 points (fans), from the largest run: worker-seconds per "
          "point of all task stages and the measured overhead per task, both assumed constant "
          "(perfect load balance, the shared file system as fast as the local disk, the "
          "client's merge work O(tiles)):")
    print("| workers | compute (s) | overhead (s) | total (s) |")
    print("|---|---|---|---|")
    for w, compute, overhead, total in extrapolate(largest, args.tile_points):
        print(f"| {w} | {compute:.0f} | {overhead:.1f} | {total:.0f} |")


if __name__ == "__main__":
    main()
