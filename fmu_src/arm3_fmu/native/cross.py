"""Cross-compiled binaries of the native FMUs with the PyPI ``ziglang`` toolchain.

``python -m ziglang cc -target <triple>`` builds the same sources for Windows, macOS and
Linux on ARM. They cannot run here; ``tests/native/test_native_cross.py`` inspects their
formats and exported symbols.

FMI 3 names the platform folders (``x86_64-windows`` ...). FMI 2 defines only ``win64``,
``darwin64`` and ``linux64`` for 64-bit x86, so ARM binaries of the FMI 2 FMU use the FMI 3
names (``aarch64-darwin``, ``aarch64-linux``), which fmpy also looks for.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from arm3_fmu.native import model_description as md
from arm3_fmu.native.sources import CFLAGS, c_files, fmi_headers, sources, write_sources

# zig target -> (FMI 2 folder, FMI 3 folder, file extension). Linux names its glibc (2.17),
# so the binary loads on distributions older than the build machine.
TARGETS: dict[str, tuple[str, str, str]] = {
    "x86_64-windows-gnu": ("win64", "x86_64-windows", ".dll"),
    "x86_64-macos": ("darwin64", "x86_64-darwin", ".dylib"),
    "aarch64-macos": ("aarch64-darwin", "aarch64-darwin", ".dylib"),
    "aarch64-linux-gnu.2.17": ("aarch64-linux", "aarch64-linux", ".so"),
}


def zig_cc() -> list[str]:
    """The ziglang C compiler command; raises RuntimeError if ziglang is not installed."""
    return [str(stable_zig()), "cc"]


def stable_zig() -> Path:
    """The ``zig`` executable of the installed ``ziglang``, run from a copy at a path that
    depends only on its version: ``$ARM3_CACHE/zig/<version>/`` (default ``~/.cache/arm3``).

    Why: zig keys its global cache (``~/.cache/zig``) on its own install path, so each new
    venv recompiled MinGW's and glibc's runtimes (~70 s of CPU here; > 10 min under load)
    although the files are the same. The copy is made of hard links where the file system
    allows (uv installs ziglang as hard links to its cache), else of copies, once per
    version, and renamed into place atomically."""
    try:
        from importlib.metadata import version

        import ziglang
    except ImportError as exc:
        raise RuntimeError("cross builds need the PyPI package ziglang") from exc
    name = "zig.exe" if os.name == "nt" else "zig"
    root = Path(os.environ.get("ARM3_CACHE", Path.home() / ".cache" / "arm3")) / "zig"
    home = root / version("ziglang")
    if not (home / name).exists():
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".zig-", dir=root)) / "zig"
        shutil.copytree(Path(ziglang.__file__).parent, tmp, copy_function=_link_or_copy)
        try:
            os.rename(tmp, home)  # atomic; a concurrent build may have won the race
        except OSError:
            if not (home / name).exists():
                raise
        shutil.rmtree(tmp.parent, ignore_errors=True)
    return home / name


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def compile_target(fmi: int, target: str, out: Path, files: dict[str, bytes] | None = None) -> Path:
    """Compile the FMI ``fmi`` library of ``files`` (default: Arm3Native's ``sources``) for
    zig ``target`` to ``out``."""
    if target not in TARGETS:
        raise ValueError(f"target must be one of {sorted(TARGETS)}, got {target!r}")
    files = files if files is not None else sources(fmi)
    with tempfile.TemporaryDirectory(prefix="arm3_native_x_") as tmp:
        work = Path(tmp)
        write_sources(files, work)
        cmd = [*zig_cc(), "-target", target, *CFLAGS, f"-ffile-prefix-map={work}=."]
        cmd += ["-I.", f"-I{fmi_headers()}", *c_files(fmi), "-shared", "-o", "out"]
        # -s: no debug map, whose object paths (zig's cache) would differ between builds.
        cmd.append("-s")
        if not target.endswith("windows-gnu"):
            cmd.append("-lm")
        r = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=900)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stdout}{r.stderr}")
        data = (work / "out").read_bytes()
    if target.endswith("windows-gnu"):
        data = zero_pe_timestamps(data)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)
    return out


def zero_pe_timestamps(data: bytes) -> bytes:
    """The DLL with its link-time stamps set to 0 (zig's linker has no /Brepro), so the
    same sources give the same bytes; the PE checksum is recomputed."""
    import pefile

    pe = pefile.PE(data=data)
    pe.FILE_HEADER.TimeDateStamp = 0
    if hasattr(pe, "DIRECTORY_ENTRY_EXPORT"):
        pe.DIRECTORY_ENTRY_EXPORT.struct.TimeDateStamp = 0
    for entry in getattr(pe, "DIRECTORY_ENTRY_DEBUG", []):
        entry.struct.TimeDateStamp = 0
    pe.OPTIONAL_HEADER.CheckSum = pe.generate_checksum()
    return bytes(pe.write())


def cross_binaries(
    fmi: int,
    scratch: Path,
    files: dict[str, bytes] | None = None,
    identifier: str = md.MODEL_IDENTIFIER,
) -> dict[str, bytes]:
    """``{zip entry: bytes}`` of every cross target for the FMI ``fmi`` FMU of ``files``."""
    # Two compilers at a time, Windows first: from an empty zig cache its MinGW C runtime
    # takes ~70 s to build, the other three targets ~25 s together, so they overlap.
    with ThreadPoolExecutor(max_workers=2) as pool:
        libs = {
            target: pool.submit(compile_target, fmi, target, scratch / f"{target}{ext}", files)
            for target, (_, _, ext) in TARGETS.items()
        }
        entries = {}
        for target, (dir2, dir3, ext) in TARGETS.items():  # the zip's order stays fixed
            folder = dir2 if fmi == 2 else dir3
            entries[f"binaries/{folder}/{identifier}{ext}"] = libs[target].result().read_bytes()
    return entries
