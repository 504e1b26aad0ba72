"""The cores a process may use: its affinity, capped by a container's cgroup CPU quota."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from rubdx.cores import cgroup_cpu_limit, usable_cores


@pytest.mark.parametrize("files,limit", [
    ({}, None),  # no cgroup files: no quota
    ({"cpu.max": "max 100000\n"}, None),  # v2, unlimited
    ({"cpu.max": "150000 100000\n"}, 1.5),  # v2, --cpus=1.5
    ({"cpu.max": "50000 100000"}, 0.5),
    ({"cpu.max": "garbage"}, None),
    ({"cpu/cpu.cfs_quota_us": "-1", "cpu/cpu.cfs_period_us": "100000"}, None),  # v1, unlimited
    ({"cpu/cpu.cfs_quota_us": "300000", "cpu/cpu.cfs_period_us": "100000"}, 3.0),  # v1 under cpu/
    ({"cpu.cfs_quota_us": "200000", "cpu.cfs_period_us": "50000"}, 4.0),  # v1 mounted at the root
])
def test_the_quota_is_read_from_cgroup_v2_or_v1_files(tmp_path: Path, files: dict, limit) -> None:
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    assert cgroup_cpu_limit(tmp_path) == (None if limit is None else pytest.approx(limit))


@pytest.mark.parametrize("quota,cores", [(None, 8), ("150000 100000", 2), ("50000 100000", 1),
                                         ("1600000 100000", 8), ("200000 100000", 2)])
def test_usable_cores_is_the_affinity_capped_by_the_quota_rounded_up(monkeypatch, tmp_path, quota, cores) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(8)))
    if quota is not None:
        (tmp_path / "cpu.max").write_text(quota)
    assert usable_cores(tmp_path) == cores
