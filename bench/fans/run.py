#!/usr/bin/python3
"""The fan pipeline against its peers, whole processes with reading and writing, one run.

    bench/fans/run.py BUILD_DIR [--sizes 37706,170000,1000000] [--out out/bench/fans.json]
                      [--repeat 3] [--threads N] [--no-cloudcompare]

For each size, bunny00.off (CGAL's demo data, unpacked by scripts/setup) is sampled
area-uniformly with a fixed seed by `pointfan sample`, which also writes each sample's true
normal (that of the face it lies on). Then, on the same file:
  - `pointfan fans` (neighbourhoods + normals + MST orientation + fans + dedup, k = 8);
  - CGAL jet_estimate_normals + mst_orient_normals (k = 8): bench/fans/cgal_normals_peer;
  - CloudCompare -OCTREE_NORMALS R -ORIENT_NORMS_MST 8, R the radius holding about 8
    neighbours (sqrt(8 / (pi * density)), density = points / mesh area).
Each is timed as a whole process with its peak resident memory, --repeat times, the methods
alternating (pointfan, CGAL, CloudCompare, pointfan, ...); every run and the median are kept.

Same conditions: every process gets --threads threads (default: all cores) where it has a
setting (`pointfan --threads`, the CGAL peer's --threads); CloudCompare 2.11 has none and uses
all cores (QThread::idealThreadCount). `pointfan` and the CGAL peer both link the programs'
operator new (apps/pointfan/huge_pages.cpp) and run with the machine's default, set
explicitly (bench/allocator.py: huge pages for large blocks unless the kernel reports free
pages to the host); CloudCompare, an external program, allocates with plain malloc, so where
that default is huge pages `pointfan fans` is run a second time under POINTFAN_ALLOCATOR=system
(plain malloc too) and CloudCompare is compared with that row. Every row says its process's
allocator and threads. Orientation is scored as the share of points whose normal has a positive dot product
with the true normal (all three keep the input order). The fitted exponent of time against
points (log-log least squares over the sizes) shows the growth. JSON on --out, a table on
stdout.
"""

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "bench"))
from allocator import HUGE, SYSTEM, machine_default  # noqa: E402  (the allocator names in the JSON)


def run(command, env=None):
    """Runs a command; returns (wall seconds, peak RSS bytes); raises on failure.

    The peak memory comes from GNU time (`/usr/bin/time -f %M`): a child forked from this
    Python process inherits its high-water mark (~50 MB with NumPy loaded) across exec, so
    wait4's ru_maxrss would floor every figure there. time itself adds ~2 MB.
    """
    start = time.perf_counter()
    proc = subprocess.Popen(["/usr/bin/time", "-f", "PFRSS %M"] + command,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    out, err = proc.communicate()
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({proc.returncode}): {err.decode()[-500:]}")
    rss = 0
    for line in err.decode().splitlines():
        if line.startswith("PFRSS "):
            rss = int(line.split()[1]) * 1024
    return wall, rss, out.decode()


def build_compiler(build):
    """The C++ compiler of BUILD_DIR (its CMakeCache.txt), as `--version` names it."""
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            for line in f:
                if line.startswith("CMAKE_CXX_COMPILER:"):
                    compiler = line.split("=", 1)[1].strip()
                    out = subprocess.run([compiler, "--version"], capture_output=True, text=True)
                    return out.stdout.splitlines()[0] if out.stdout else compiler
    except OSError:
        pass
    return "unknown"


def machine_description(build):
    """The keys `pointfan table1` writes for its machine (apps/pointfan/report.cpp); the
    compiler is that of the build measured."""
    def first(path, key):
        try:
            with open(path) as f:
                for line in f:
                    if line.startswith(key):
                        return line[len(key):].lstrip(" \t:=\"").rstrip().rstrip('"').rstrip()
        except OSError:
            pass
        return ""
    mem = first("/proc/meminfo", "MemTotal").split()
    return {"cpu": first("/proc/cpuinfo", "model name"), "cores": os.cpu_count(),
            "memory_bytes": int(mem[0]) * 1024 if mem else 0,
            "os": first("/etc/os-release", "PRETTY_NAME"), "compiler": build_compiler(build),
            "python": platform.python_version()}


def source_commit():
    """git rev-parse HEAD of this tree; "unknown" when it is not a git checkout."""
    try:
        out = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        return out if len(out) == 40 else "unknown"
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def fitted_exponent(sizes, seconds):
    xs = [math.log(n) for n in sizes]
    ys = [math.log(s) for s in seconds]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    # One size has no slope: None (JSON null; NaN is not JSON).
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else None


def mesh_area(pf, mesh):
    import numpy as np
    m = pf.read_mesh(mesh)
    p = np.asarray(m.vertices.positions)
    f = np.asarray(m.faces, dtype=np.int64)
    cross = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    return 0.5 * float(np.linalg.norm(cross, axis=1).sum())


def correct_share(pf, result, truth):
    import numpy as np
    n_true = np.asarray(truth.normals, dtype=np.float64)
    n = np.asarray(pf.read(result).normals, dtype=np.float64)
    if n.shape != n_true.shape:
        return None
    return float(np.mean(np.einsum("ij,ij->i", n, n_true) > 0))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("build")
    ap.add_argument("--sizes", default="37706,170000,1000000")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench", "fans.json"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--mesh", default=os.path.join(ROOT, "data", "meshes", "bunny00.off"))
    ap.add_argument("--threads", type=int, default=0,
                    help="threads of pointfan and the CGAL peer (0 = all cores)")
    ap.add_argument("--no-cloudcompare", action="store_true")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    threads = args.threads if args.threads > 0 else os.cpu_count()

    build = os.path.abspath(args.build)
    sys.path.insert(0, os.path.join(build, "python"))
    import pointfan as pf

    pointfan = os.path.join(build, "apps", "pointfan", "pointfan")
    cgal = os.path.join(build, "bench", "fans", "cgal_normals_peer")
    cloudcompare = None if args.no_cloudcompare else "/usr/bin/CloudCompare"
    if cloudcompare and not os.path.exists(cloudcompare):
        print("CloudCompare not installed (Debian cloudcompare): left out", file=sys.stderr)
        cloudcompare = None
    area = mesh_area(pf, args.mesh)
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    sizes = [int(s) for s in args.sizes.split(",")]
    default = machine_default()
    rows = []
    with tempfile.TemporaryDirectory(prefix="pf-bench-fans-") as tmp:
        for n in sizes:
            sample = os.path.join(tmp, f"sample-{n}.ply")
            run([pointfan, "sample", args.mesh, "--points", str(n), "--out", sample, "--seed", "1",
                 "--quiet"])
            truth = pf.read(sample)
            radius = math.sqrt(8.0 / (math.pi * n / area))
            # The paper's fans (every distinct fan triangle): the peers compute normals only, and
            # the selection of the default set is not theirs to match.
            fans = [pointfan, "fans", sample, "--out", os.path.join(tmp, "fans.ply"), "--k", "8",
                    "--triangles", "all", "--quiet", "--threads", str(threads)]
            # name: (command, output, environment, allocator, threads, compared with)
            ours = dict(env, POINTFAN_ALLOCATOR=default)
            methods = {
                "pointfan fans": (fans, os.path.join(tmp, "fans.ply"), ours, default, threads, None),
                "CGAL jet normals + MST": (
                    [cgal, sample, os.path.join(tmp, "cgal.ply"), "8", "--threads", str(threads)],
                    os.path.join(tmp, "cgal.ply"), ours, default, threads, "pointfan fans"),
            }
            if cloudcompare:
                cc_out = os.path.join(tmp, "cc.ply")
                versus = "pointfan fans"
                if default != SYSTEM:
                    versus = "pointfan fans (system allocator)"
                    methods[versus] = (fans, os.path.join(tmp, "fans.ply"),
                                       dict(env, POINTFAN_ALLOCATOR=SYSTEM), SYSTEM, threads, None)
                methods["CloudCompare normals + MST"] = (
                    [cloudcompare, "-SILENT", "-AUTO_SAVE", "OFF", "-O", sample, "-OCTREE_NORMALS",
                     f"{radius:.6g}", "-ORIENT_NORMS_MST", "8", "-C_EXPORT_FMT", "PLY",
                     "-SAVE_CLOUDS", "FILE", cc_out], cc_out, env, SYSTEM, os.cpu_count(), versus)
            # Alternating: every method once, then again, --repeat times.
            walls = {name: [] for name in methods}
            rss = {name: 0 for name in methods}
            shares = {}
            for _ in range(args.repeat):
                for name, (command, output, environment, _, _, _) in methods.items():
                    wall, peak, _ = run(command, env=environment)
                    walls[name].append(wall)
                    rss[name] = max(rss[name], peak)
                    if name not in shares:
                        shares[name] = correct_share(pf, output, truth)
            for name, (command, output, environment, allocator, nthreads, versus) in methods.items():
                row = {"method": name, "points": n, "seconds": statistics.median(walls[name]),
                       "seconds_runs": walls[name], "peak_rss_bytes": rss[name],
                       "bytes_per_point": rss[name] / n, "correctly_oriented": shares[name],
                       "allocator": allocator, "threads": nthreads, "compared_with": versus}
                # An MST orientation is right up to one global sign when its seed was not
                # oriented outward (CloudCompare's): consistency is the larger of the two shares.
                share = row["correctly_oriented"]
                row["consistently_oriented"] = None if share is None else max(share, 1 - share)
                if name.startswith("CloudCompare"):
                    row["radius"] = radius
                rows.append(row)
                print(f"{name:34s} {n:>9d} points  {row['seconds']:8.3f} s  "
                      f"{rss[name] / 2**20:8.1f} MiB ({row['bytes_per_point']:.0f} B/pt)  "
                      f"outward: {row['correctly_oriented']}  consistent: {row['consistently_oriented']}", flush=True)
    summary = {}
    for name in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == name]
        summary[name] = {"fitted_exponent": fitted_exponent([r["points"] for r in mine],
                                                            [r["seconds"] for r in mine])}
    for r in rows:
        if r["compared_with"]:
            ours = next(o for o in rows
                        if o["method"] == r["compared_with"] and o["points"] == r["points"])
            r["speedup_of_pointfan"] = r["seconds"] / ours["seconds"]
    for name, s in summary.items():
        if s["fitted_exponent"] is not None:
            print(f"{name:34s} time ~ n^{s['fitted_exponent']:.3f}")
    for r in rows:
        if "speedup_of_pointfan" in r:
            print(f"{r['compared_with']} is {r['speedup_of_pointfan']:.2f}x faster than "
                  f"{r['method']} at {r['points']}")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    report = {"machine": machine_description(build), "commit": source_commit(), "mesh": args.mesh,
              "repeat": args.repeat,
              "order": "alternating: every method once per round, --repeat rounds",
              "threads": {name: t for name, (_, _, _, _, t, _) in methods.items()},
              "allocator_default": default,
              "allocators": {HUGE: "the programs' operator new (apps/pointfan/huge_pages.cpp): "
                                   "blocks of 4 MiB or more 2 MiB-aligned with MADV_HUGEPAGE",
                             SYSTEM: "glibc malloc (POINTFAN_ALLOCATOR=system for pointfan; "
                                     "CloudCompare's own)"},
              "rows": rows, "summary": summary}
    with open(args.out, "w") as f:
        json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
