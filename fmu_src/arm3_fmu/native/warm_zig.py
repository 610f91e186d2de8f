"""Warm zig's cache for the Windows cross build while the rest of the venv installs.

    PYTHONPATH=fmu_src python -m arm3_fmu.native.warm_zig    # needs only ziglang, fmpy, pefile

From an empty cache, the first ``zig cc -target x86_64-windows-gnu`` compiles MinGW's C
runtime: ~70 s of CPU on this 2-core box, most of the native FMU build. ``make venv`` installs
ziglang and fmpy first, runs this in the background while uv downloads the other packages
(network-bound), and waits for it, so the ``fmu`` stage finds the runtime cached. It compiles
this machine's glibc-2.17 Linux binary (zig builds that glibc's stubs once) and the FMI 2
Windows binary exactly as the build does (``cross.compile_target``): zig keys its
runtime build on more than the flags (a one-line source got a different one), so nothing
less reliably warms the right entry. A failure only costs time: it says so and exits 0.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

TARGET = "x86_64-windows-gnu"


def main() -> int:
    try:
        from arm3_fmu.native import build, cross

        with tempfile.TemporaryDirectory(prefix="arm3_warm_zig_") as tmp:
            # This machine's glibc-2.17 build first (every native FMU needs it), then Windows.
            build.compile_native(2, Path(tmp) / "warm.so")
            cross.compile_target(2, TARGET, Path(tmp) / "warm.dll")
    except Exception as exc:  # an optimisation only: the fmu stage builds it anyway
        print(
            f"warm_zig: no warm-up ({exc}); the fmu stage will build the runtime", file=sys.stderr
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
