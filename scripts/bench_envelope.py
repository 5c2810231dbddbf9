#!/usr/bin/python3
"""Runs one benchmark command and wraps its JSON in an envelope that says where it came from.

    scripts/bench_envelope.py NAME --out out/bench/NAME.json --result RAW.json
                              [--stdout FILE] [--env VAR=VALUE ...] [--build build/release]
                              -- COMMAND [ARG ...]

Runs COMMAND from the current folder (the repository root, as scripts/bench does), its stdout
to FILE when --stdout is given, with VAR=VALUE added to the environment. When it exits 0, reads
RAW.json (the bench program's own JSON) and writes, atomically, OUT:

    {"name": NAME, "date": start time (UTC, ISO 8601), "wall_seconds": the command's wall time,
     "commit": `git rev-parse HEAD`, "dirty": whether `git status --porcelain` lists anything,
     "machine": {"cpu", "cores", "memory_gib", "os", "kernel", "compiler"},
     "load_average_before": the 1, 5 and 15 minute load averages when it started,
     "command": the exact command line (environment and redirection included),
     "result": RAW.json's contents}

A failing command leaves OUT untouched and exits with the command's code (1 when it was killed
by a signal); a RAW.json that is missing or not JSON is an error naming the file (exit 1). When
RAW.json is the command's stdout, lines a library printed before the JSON (Open3D's warnings)
are kept apart, as "stdout_before_result".
scripts/figures reads these envelopes (copied into docs/figures/) and writes the README's
figures from them.
"""

import argparse
import datetime
import json
import os
import platform
import shlex
import subprocess
import sys
import time


def first_value(path, key):
    """The text after `key ... :` (or `key=`) on the first line of `path` that starts with key."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(key):
                    rest = line[len(key):].lstrip()
                    rest = rest[1:] if rest[:1] in (":", "=") else rest
                    return rest.strip().strip('"')
    except OSError:
        pass
    return None


def compiler_version(build):
    """First line of `CXX --version` for the compiler the build folder was configured with."""
    compiler = None
    cache = os.path.join(build, "CMakeCache.txt")
    try:
        with open(cache) as f:
            for line in f:
                if line.startswith("CMAKE_CXX_COMPILER:"):
                    compiler = line.split("=", 1)[1].strip()
    except OSError:
        pass
    if not compiler:
        return None
    try:
        out = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return compiler
    return out.stdout.splitlines()[0].strip() if out.stdout else compiler


def machine(build):
    mem_kib = first_value("/proc/meminfo", "MemTotal")
    mem_gib = None
    if mem_kib:
        mem_gib = round(int(mem_kib.split()[0]) / 2 ** 20, 1)
    return {
        "cpu": first_value("/proc/cpuinfo", "model name") or platform.processor() or None,
        "cores": os.cpu_count(),
        "memory_gib": mem_gib,
        "os": first_value("/etc/os-release", "PRETTY_NAME") or platform.system(),
        "kernel": platform.release(),
        "compiler": compiler_version(build),
    }


def git(*args):
    out = subprocess.run(["git", *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"bench_envelope: git {' '.join(args)} failed: {out.stderr.strip()}")
    return out.stdout


def read_result(path, lenient):
    """The JSON in `path`, and the text before it. Where the JSON came on the program's stdout
    (lenient), a library may have printed a line first (Open3D's warnings do): the JSON then
    starts at the first line that opens an object or a list, and that text is kept beside it."""
    with open(path) as f:
        text = f.read()
    try:
        return json.loads(text), ""
    except json.JSONDecodeError:
        if not lenient:
            raise
    offset = 0
    for line in text.splitlines(keepends=True):
        if line.rstrip() in ("{", "["):
            value, end = json.JSONDecoder().raw_decode(text, offset)
            if text[end:].strip():
                raise json.JSONDecodeError("text after the JSON", text, end)
            return value, text[:offset]
        offset += len(line)
    return json.loads(text), ""  # raises the original error


def main():
    argv = sys.argv[1:]
    if "--" not in argv:
        print(__doc__, file=sys.stderr)
        return 2
    split = argv.index("--")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("name")
    ap.add_argument("--out", required=True)
    ap.add_argument("--result", required=True)
    ap.add_argument("--stdout")
    ap.add_argument("--env", action="append", default=[])
    ap.add_argument("--build", default="build/release")
    args = ap.parse_args(argv[:split])
    command = argv[split + 1:]
    if not command:
        ap.error("no command after --")

    extra = {}
    for item in args.env:
        if "=" not in item:
            ap.error(f"--env {item}: expected VAR=VALUE")
        key, value = item.split("=", 1)
        extra[key] = value
    line = " ".join([f"{k}={shlex.quote(v)}" for k, v in extra.items()] + [shlex.join(command)])
    if args.stdout:
        line += f" > {shlex.quote(args.stdout)}"

    commit = git("rev-parse", "HEAD").strip()
    dirty = bool(git("status", "--porcelain").strip())
    load_before = [round(x, 2) for x in os.getloadavg()]
    started = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    print(f"scripts/bench: {line}", file=sys.stderr, flush=True)
    start = time.perf_counter()
    stdout = open(args.stdout, "w") if args.stdout else None
    try:
        code = subprocess.run(command, stdout=stdout, env=dict(os.environ, **extra)).returncode
    finally:
        if stdout:
            stdout.close()
    wall = time.perf_counter() - start
    if code != 0:
        print(f"scripts/bench: {args.name}: the command exited with {code}; {args.out} not written",
              file=sys.stderr)
        return code if code > 0 else 1
    try:
        result, preamble = read_result(args.result, lenient=args.stdout == args.result)
    except (OSError, json.JSONDecodeError) as error:
        print(f"scripts/bench: {args.result}: no benchmark JSON ({error})", file=sys.stderr)
        return 1

    envelope = {
        "name": args.name,
        "date": started.isoformat().replace("+00:00", "Z"),
        "wall_seconds": round(wall, 3),
        "commit": commit,
        "dirty": dirty,
        "machine": machine(args.build),
        # Other work on the machine when the run started (1, 5 and 15 minute load averages).
        "load_average_before": load_before,
        "command": line,
        "result": result,
    }
    if preamble:
        envelope["stdout_before_result"] = preamble
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    temporary = args.out + ".tmp"
    with open(temporary, "w") as f:
        json.dump(envelope, f, indent=1)
        f.write("\n")
    os.replace(temporary, args.out)
    print(f"scripts/bench: {args.name}: {args.out} ({wall:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
