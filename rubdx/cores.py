"""How many cores this process may use: its CPU affinity, capped by a cgroup CPU quota.

A container started with a CPU limit (``docker run --cpus=1.5``, a Kubernetes ``limits.cpu``)
still sees every core of the host in its affinity mask; the quota is in the cgroup's files
(cgroup v2 ``cpu.max``: ``QUOTA PERIOD`` or ``max PERIOD``; v1 ``cpu.cfs_quota_us`` and
``cpu.cfs_period_us``, quota -1 for none; the Linux kernel's cgroup documentation). More
processes than the quota allows only take turns on it, each slower.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

CGROUP_ROOT = Path("/sys/fs/cgroup")


def _read(path: Path) -> str | None:
    try:
        return path.read_text().strip()
    except (OSError, UnicodeDecodeError):
        return None


def cgroup_cpu_limit(root: Path | None = None) -> float | None:
    """The CPU quota in cores (quota / period) of the cgroup mounted at ``root``, as a container sees
    its own, or None where none is set or none can be read. Reads ``root``'s v2 ``cpu.max``, else its
    v1 ``cpu/cpu.cfs_quota_us`` or ``cpu.cfs_quota_us`` with the matching period. None: CGROUP_ROOT."""
    root = Path(CGROUP_ROOT if root is None else root)
    v2 = _read(root / "cpu.max")
    if v2 is not None:
        parts = v2.split()
        if len(parts) == 2 and parts[0] != "max":
            try:
                quota, period = float(parts[0]), float(parts[1])
            except ValueError:
                return None
            return quota / period if quota > 0 and period > 0 else None
        return None
    for folder in (root / "cpu", root):
        quota, period = _read(folder / "cpu.cfs_quota_us"), _read(folder / "cpu.cfs_period_us")
        if quota is None or period is None:
            continue
        try:
            q, p = float(quota), float(period)
        except ValueError:
            return None
        return q / p if q > 0 and p > 0 else None
    return None


def usable_cores(root: Path | None = None) -> int:
    """Cores this process may use: ``os.sched_getaffinity``'s count (``os.cpu_count`` where there is
    none), capped by the cgroup quota rounded up (``cgroup_cpu_limit``), at least 1."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    limit = cgroup_cpu_limit(root)
    if limit is not None:
        n = min(n, math.ceil(limit - 1e-9))
    return max(1, n)
