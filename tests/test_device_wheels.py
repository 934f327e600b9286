"""scripts/slim_wheels.py: the carried wheels lose what the GPU machine never loads, and nothing else."""

from __future__ import annotations

import zipfile

import pytest

from tests.conftest import load_script

KEPT = ["mujoco/__init__.py", "mujoco/libmujoco.so.3.17.0", "mujoco/mjx/_src/io.py",
        "mujoco/testdata/model.xml"]
DROPPED = ["mujoco/experimental/studio/window.so", "mujoco/mjx/test_data/barkour_v0/body.stl"]


def _wheel(path):
    record = "".join(f"{name},sha256=x,1\n" for name in KEPT + DROPPED)
    with zipfile.ZipFile(path, "w") as wheel:
        for name in KEPT + DROPPED:
            wheel.writestr(name, b"payload of " + name.encode())
        wheel.writestr("mujoco-3.17.0.dist-info/RECORD", record + "mujoco-3.17.0.dist-info/RECORD,,\n")
    return path


def test_slimming_drops_the_two_folders_from_the_files_and_the_record_and_keeps_the_rest(tmp_path):
    slim_wheels = load_script("slim_wheels")
    wheel = _wheel(tmp_path / "mujoco-3.17.0-cp312-cp312-manylinux_2_28_x86_64.whl")
    before, after = slim_wheels.slim(wheel)
    assert after < before
    with zipfile.ZipFile(wheel) as slimmed:
        names = slimmed.namelist()
        record = slimmed.read("mujoco-3.17.0.dist-info/RECORD").decode().splitlines()
        assert [slimmed.read(name) for name in KEPT] == [b"payload of " + n.encode() for n in KEPT]
    assert sorted(names) == sorted(KEPT + ["mujoco-3.17.0.dist-info/RECORD"])
    assert [line.split(",")[0] for line in record] == KEPT + ["mujoco-3.17.0.dist-info/RECORD"]
    assert slim_wheels.slim(wheel)[1] == after  # a second pass (device_wheels.sh run again) keeps it


def test_a_missing_wheel_is_named():
    slim_wheels = load_script("slim_wheels")
    with pytest.raises(SystemExit, match="no wheel at /nonexistent/mujoco.whl"):
        slim_wheels.main(["/nonexistent/mujoco.whl"])
