"""What this machine's kernel says about its memory, for the choices that depend on it.

Pure Python without the compiled module: bench/allocator.py loads this file by its path, so that
the benchmarks and the tiled driver apply one rule (the programs' allocator applies the same one
in C++, apps/pointfan/huge_pages.h).
"""

import contextlib
import ctypes
import glob
import mmap
import os
import time

#: glibc malloc's settings for a process that runs one tile after another (a Dask worker): the
#: memory a tile frees stays in the process for the next one. Dask's nanny starts its workers
#: with MALLOC_TRIM_THRESHOLD_=65536 (distributed.nanny.pre-spawn-environ), so that every free
#: at the top of the heap goes back to the kernel, and glibc maps blocks from 128 KiB to 32 MiB
#: up (and every larger one) fresh each time: the next tile faults all its memory in again.
#: Measured (one worker of a LocalCluster, the same 10^6-point tile of the 10^7 terrain four
#: times, `tile_fans` one thread): 5.56-5.70 s a tile with Dask's setting, 3.61-3.63 s from the
#: second tile on with these (one arena, no mmap'd blocks, no trimming), on an AMD EPYC virtual
#: machine whose host faults in every fresh page. The most a worker has used stays with it (peak
#: 1.3 GiB a worker in `scripts/bench distributed` at 10^8 points in tiles of 10^6, 0.7 GiB with
#: Dask's setting), well within its memory limit.
KEEP_FREED_MEMORY = {"MALLOC_ARENA_MAX": "1", "MALLOC_MMAP_MAX_": "0",
                     "MALLOC_TRIM_THRESHOLD_": str(2 ** 40)}


def keeps_freed_memory(environ):
    """Whether a process started with `environ` (a mapping) keeps its freed memory as
    KEEP_FREED_MEMORY asks."""
    return all(environ.get(name) == value for name, value in KEEP_FREED_MEMORY.items())


def keep_freed_memory_config():
    """The Dask configuration that starts a nanny's workers with KEEP_FREED_MEMORY (the nanny sets
    distributed.nanny.pre-spawn-environ before it spawns a worker; glibc reads these once, at a
    process's first allocation, so a running worker cannot take them)."""
    return {f"distributed.nanny.pre-spawn-environ.{name}": value
            for name, value in KEEP_FREED_MEMORY.items()}


@contextlib.contextmanager
def workers_keeping_freed_memory():
    """While open, the Dask nannies this process starts (and their restarts of a worker) give
    their workers KEEP_FREED_MEMORY: through Dask's configuration and this process's environment
    too, since a nanny takes a variable its environment already has over its configuration (and
    Dask leaves its own there, e.g. from a cluster this process started before). Both are as
    they were afterwards."""
    import dask

    saved = {name: os.environ.get(name) for name in KEEP_FREED_MEMORY}
    os.environ.update(KEEP_FREED_MEMORY)
    try:
        with dask.config.set(keep_freed_memory_config()):
            yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def free_page_reporting():
    """Whether a virtio-balloon device has feature bit 5 (VIRTIO_BALLOON_F_REPORTING): the kernel
    gives its free pages back to the host, and the first touch of such a page again is a fault
    in the host."""
    for path in glob.glob("/sys/bus/virtio/drivers/virtio_balloon/virtio*/features"):
        try:
            with open(path) as f:
                bits = f.read()
        except OSError:
            continue
        if len(bits) > 5 and bits[5] == "1":
            return True
    return False


def _first_touch_seconds(huge):
    """Seconds to write a fresh 2 MiB-aligned 2 MiB block once, one byte per 4 KiB page, on a
    transparent huge page (``huge``) or on 4 KiB pages: as pf::allocator::firstTouchSeconds in
    apps/pointfan/huge_pages.h."""
    size = 2 << 20
    with mmap.mmap(-1, 2 * size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS) as m:
        address = ctypes.addressof(ctypes.c_char.from_buffer(m))
        start = (-address) % size
        advice = mmap.MADV_HUGEPAGE if huge else mmap.MADV_NOHUGEPAGE
        m.madvise(advice, start, size)
        t = time.perf_counter()
        for offset in range(start, start + size, 4096):
            m[offset] = 1
        return time.perf_counter() - t


def huge_pages_pay():
    """Whether blocks on transparent huge pages are faster to fault in here than on 4 KiB pages:
    two fresh 2 MiB blocks of each kind written in alternation, the rule of the programs'
    allocator (pf::allocator::hugePagesPay in apps/pointfan/huge_pages.h, which says why it
    measures instead of going by free_page_reporting)."""
    if not hasattr(mmap, "MADV_HUGEPAGE"):
        return False
    try:
        huge = small = 0.0
        for _ in range(2):
            small += _first_touch_seconds(False)
            huge += _first_touch_seconds(True)
    except (OSError, ValueError, TypeError):
        return False
    return huge < small
