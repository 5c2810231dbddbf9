"""What this machine's kernel says about its memory, for the choices that depend on it.

Pure Python without the compiled module: bench/allocator.py loads this file by its path, so that
the benchmarks and the tiled driver apply one rule (the programs' allocator applies the same one
in C++, apps/pointfan/huge_pages.h).
"""

import glob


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
