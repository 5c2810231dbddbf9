#!/usr/bin/python3
"""Each baseline of `pointfan reconstruct --settings defaults` against its library called directly.

    bench/baselines/run.py BUILD_DIR [--sizes 47109,160940] [--methods M,...] [--repeat 3]
                           [--threads N] [--out out/bench/baselines.json] [--mesh OFF]
                           [--pointfan PATH]

Issue 19 asks that, at its library's documented defaults, each baseline's time in pointfan be
within 1.3x of calling the same library function directly on the same points in the same run.
For each size, bunny00.off (CGAL's demo data, unpacked by scripts/setup) is sampled
area-uniformly by `pointfan sample --seed 1`, which writes each point's normal (that of the
face it lies on). Then, for each method, on that one file and alternating (ours, peer, ours,
peer, ...) --repeat times:
  ours: pointfan reconstruct S.ply --method M --settings defaults --out X.ply --json J.json
  peer: bench/baselines/baseline_peer S.ply --method M --json P.json
both with --threads N and OMP_NUM_THREADS=N (PCL and Open3D parallelise with OpenMP), both
linking pointfan's operator new and run with the machine's default allocator, set explicitly
(bench/allocator.py). Each side's time is its `seconds.library`: the library's
own calls only, measured inside the process (reading, conversion, spacing and clean-up are
timed apart by both). The row gives the medians, ours / peer, whether that is at most 1.3, and
the face counts of both (pointfan's after its clean-up) and the parameters both name but set
differently (a sign that the two do not run the same call). JSON on --out (rewritten after every
row, so that an interrupted run keeps what it measured), a table on stdout. Exit 1 when a
command failed or a method is over 1.3x.
"""

import argparse
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "bench"))
from allocator import machine_default  # noqa: E402
METHODS = ["cgal-delaunay", "cgal-alpha", "cgal-poisson", "pcl-gp3", "pcl-hoppe", "open3d-bpa"]
# The acceptance bound of issue 19: ours at defaults at most this many times the direct call.
TOLERANCE = 1.3


def first_value(path, key):
    """The value on the first line of `path` starting with `key` ("key : v" or KEY="v"), or None."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(key):
                    return line.split(":" if ":" in line else "=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return None


def package_version(name):
    proc = subprocess.run(["dpkg-query", "-W", "-f=${Version}", name], capture_output=True, text=True)
    return proc.stdout.strip() if proc.returncode == 0 else None


def machine():
    mem = first_value("/proc/meminfo", "MemTotal")
    libraries = {p: package_version(p)
                 for p in ("libcgal-dev", "libpcl-dev", "libopen3d-dev", "libeigen3-dev", "libtbb-dev")}
    return {"cpu": first_value("/proc/cpuinfo", "model name"), "cores": os.cpu_count(),
            "memory_bytes": int(mem.split()[0]) * 1024 if mem else None,
            "os": first_value("/etc/os-release", "PRETTY_NAME"), "kernel": platform.release(),
            "libraries": {p: v for p, v in libraries.items() if v}}


def commit():
    def git(*args):
        return subprocess.run(["git", "-C", ROOT] + list(args), capture_output=True, text=True).stdout.strip()
    return {"commit": git("rev-parse", "HEAD") or None,
            "dirty": bool(git("status", "--porcelain", "--untracked-files=no"))}


def run(command, env):
    """Runs a command; returns its wall seconds; raises RuntimeError with its stderr on failure."""
    start = time.perf_counter()
    proc = subprocess.run(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(command)} failed ({proc.returncode}): {proc.stderr.decode()[-600:]}")
    return time.perf_counter() - start


def side(runs):
    """Medians and the figures of one side's runs (each a parsed --json)."""
    times = [r["seconds"]["library"] for r in runs]
    last = runs[-1]
    out = {"seconds_library": statistics.median(times), "seconds_library_all": times,
           "faces": last["faces"], "vertices": last["vertices"],
           "faces_all": [r["faces"] for r in runs], "seconds_all": [r["seconds"] for r in runs],
           "parameters": last.get("parameters", {})}
    for key in ("settings", "choices", "points", "threads"):
        if key in last:
            out[key] = last[key]
    return out


def differing(ours, peer):
    """Parameters named alike on both sides whose values differ (relative 1e-6: both print
    doubles, ours may derive a length in another order of operations), as {name: [ours, peer]}."""
    out = {}
    for key in sorted(set(ours) & set(peer)):
        a, b = ours[key], peer[key]
        if isinstance(a, (int, float)) and isinstance(b, (int, float)):
            if abs(a - b) > 1e-6 * max(abs(a), abs(b)):
                out[key] = [a, b]
        elif a != b:
            out[key] = [a, b]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("build")
    ap.add_argument("--sizes", default="47109,160940")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count(),
                    help="threads of both sides (default: all cores)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench", "baselines.json"))
    ap.add_argument("--mesh", default=os.path.join(ROOT, "data", "meshes", "bunny00.off"))
    ap.add_argument("--pointfan", help="the pointfan program (default: BUILD_DIR/apps/pointfan/pointfan)")
    args = ap.parse_args()

    build = os.path.abspath(args.build)
    pointfan = os.path.abspath(args.pointfan) if args.pointfan else os.path.join(build, "apps", "pointfan", "pointfan")
    peer = os.path.join(build, "bench", "baselines", "baseline_peer")
    methods = [m for m in args.methods.split(",") if m]
    for m in methods:
        if m not in METHODS:
            ap.error(f"--methods: unknown method {m} (known: {', '.join(METHODS)})")
    for program, target in ((pointfan, "pointfan"), (peer, "baseline_peer")):
        if not os.access(program, os.X_OK):
            ap.error(f"{program}: not built (cmake --build --preset release --target {target})")
    if args.repeat < 1 or args.threads < 1:
        ap.error("--repeat and --threads must be at least 1")
    sizes = [int(s) for s in args.sizes.split(",")]
    threads = str(args.threads)
    allocator = machine_default()
    env = dict(os.environ, OMP_NUM_THREADS=threads, POINTFAN_ALLOCATOR=allocator)

    result = {"bench": "baselines", "machine": machine(), **commit(), "threads": args.threads,
              "omp_num_threads": args.threads, "allocator": f"{allocator} (both sides)",
              "repeat": args.repeat, "mesh": os.path.relpath(args.mesh, ROOT), "sizes": sizes,
              "methods": methods, "settings": "defaults", "tolerance": TOLERANCE,
              "time": "seconds.library, median of the runs, each side alternating", "rows": []}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)

    def save():
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
            f.write("\n")

    failed = False
    with tempfile.TemporaryDirectory(prefix="pf-bench-baselines-") as tmp:
        def shown(command):  # as run, from the repository root, the temporary folder named WORK
            return shlex.join(command).replace(tmp, "WORK").replace(ROOT + os.sep, "")

        for n in sizes:
            sample = os.path.join(tmp, f"sample-{n}.ply")
            sample_command = [pointfan, "sample", args.mesh, "--points", str(n), "--out", sample,
                              "--seed", "1", "--quiet"]
            run(sample_command, env)
            info = os.path.join(tmp, "info.json")
            run([pointfan, "info", sample, "--json", info, "--quiet"], env)
            with open(info) as f:
                if not json.load(f)["has_normals"]:
                    raise RuntimeError(f"{shown(sample_command)} wrote no normals")
            for m in methods:
                ours_json = os.path.join(tmp, "ours.json")
                peer_json = os.path.join(tmp, "peer.json")
                ours_command = [pointfan, "reconstruct", sample, "--method", m, "--settings", "defaults",
                                "--out", os.path.join(tmp, "ours.ply"), "--json", ours_json,
                                "--threads", threads, "--quiet"]
                peer_command = [peer, sample, "--method", m, "--json", peer_json, "--threads", threads]
                row = {"method": m, "points": n,
                       "commands": {"sample": shown(sample_command), "ours": shown(ours_command),
                                    "peer": shown(peer_command), "environment": f"OMP_NUM_THREADS={threads}"}}
                ours_runs, peer_runs = [], []
                try:
                    for _ in range(args.repeat):
                        for command, path, runs in ((ours_command, ours_json, ours_runs),
                                                    (peer_command, peer_json, peer_runs)):
                            wall = run(command, env)
                            with open(path) as f:
                                figures = json.load(f)
                            figures["seconds"]["process_wall"] = wall
                            runs.append(figures)
                except (RuntimeError, KeyError, json.JSONDecodeError) as e:
                    row["error"] = str(e)
                    failed = True
                    print(f"{m:14s} {n:>8d} points  FAILED: {e}", file=sys.stderr, flush=True)
                else:
                    row["ours"], row["peer"] = side(ours_runs), side(peer_runs)
                    ratio = row["ours"]["seconds_library"] / row["peer"]["seconds_library"]
                    row["ratio"] = ratio
                    row["within_1_3x"] = ratio <= TOLERANCE
                    peer_faces = row["peer"]["faces"]
                    row["faces_ratio"] = row["ours"]["faces"] / peer_faces if peer_faces else None
                    # Same call, same points: a parameter both name and set differently is a
                    # sign that the two sides do not run the same thing.
                    row["parameters_differing"] = differing(row["ours"]["parameters"],
                                                            row["peer"]["parameters"])
                    failed = failed or not row["within_1_3x"]
                    print(f"{m:14s} {n:>8d} points  ours {row['ours']['seconds_library']:8.3f} s "
                          f"{row['ours']['faces']:>8d} faces   peer {row['peer']['seconds_library']:8.3f} s "
                          f"{row['peer']['faces']:>8d} faces   ratio {ratio:5.2f}"
                          f"{'' if row['within_1_3x'] else '  OVER ' + str(TOLERANCE) + 'x'}", flush=True)
                result["rows"].append(row)
                save()
    measured = [r for r in result["rows"] if "ratio" in r]
    result["all_within_1_3x"] = bool(measured) and not failed
    save()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
