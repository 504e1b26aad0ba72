"""Physics simulators of rub-impact: the paper's Jeffcott rub model and the test-rig model.

Compiled kernels are cached on disk by numba. Numba invalidates a cache entry only when the
function's own file changes, not when a compiled function it calls (in another file) does, so the
cache lives in a folder named by a hash of every source file of this package.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

if not os.environ.get("NUMBA_CACHE_DIR"):
    _here = Path(__file__).resolve().parent
    _digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(_here.glob("*.py")))).hexdigest()[:16]
    numba.config.CACHE_DIR = str(_here / "__pycache__" / "numba" / _digest)
