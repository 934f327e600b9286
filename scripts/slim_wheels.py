"""Drops from the carried wheels (.whl/) what the GPU machine never loads, to stay under the 64 MiB
a device call carries: MuJoCo's `experimental/` (the Studio viewer, Dear ImGui, ImPlot: ~41 MB
unpacked) and MJX's `test_data/` (meshes of its own tests: ~16 MB). Each wheel is rewritten in
place with its RECORD listing only the files it keeps; run by scripts/device_wheels.sh.

    python scripts/slim_wheels.py .whl/mujoco-*.whl .whl/mujoco_mjx-*.whl
"""

from __future__ import annotations

import pathlib
import sys
import zipfile

DROPPED_PREFIXES = ("mujoco/experimental/", "mujoco/mjx/test_data/")


def slim(wheel: pathlib.Path) -> tuple[int, int]:
    """Rewrites `wheel` without the members under DROPPED_PREFIXES; returns (bytes before, after)."""
    before = wheel.stat().st_size
    slimmed = wheel.with_suffix(".slim")
    with zipfile.ZipFile(wheel) as source, zipfile.ZipFile(slimmed, "w", zipfile.ZIP_DEFLATED) as out:
        for info in source.infolist():
            if info.filename.startswith(DROPPED_PREFIXES):
                continue
            data = source.read(info)
            if info.filename.endswith(".dist-info/RECORD"):
                data = "".join(line for line in data.decode().splitlines(keepends=True)
                               if not line.startswith(DROPPED_PREFIXES)).encode()
            out.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    slimmed.replace(wheel)
    return before, wheel.stat().st_size


def main(paths: list[str]) -> None:
    if not paths:
        raise SystemExit(__doc__)
    for path in map(pathlib.Path, paths):
        if not path.is_file():
            raise SystemExit(f"no wheel at {path}")
        before, after = slim(path)
        print(f"{path.name}: {before / 1e6:.1f} MB -> {after / 1e6:.1f} MB")


if __name__ == "__main__":
    main(sys.argv[1:])
