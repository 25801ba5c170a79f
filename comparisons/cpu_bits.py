"""Which numpy and scipy functions change their bits with the CPU's features.

    python -m comparisons.cpu_bits [--n N]

Runs the same functions on the same random float64 inputs (N = 10**6 by
default) in one process per CPU configuration, as other machines would see
this one: numpy's SIMD targets turned off (``NPY_DISABLE_CPU_FEATURES``, read
when numpy is imported: a Haswell has no AVX-512, a Nehalem no AVX2/FMA3
either), glibc's maths variants without FMA (``GLIBC_TUNABLES``) and
OpenBLAS's kernel (``OPENBLAS_CORETYPE``). Prints, per function, how many
values differ from this host's own and by how many ulp at most ("=": none).
docs/measurements.md keeps the table of the project's host.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: numpy 2.4's dispatch targets (``numpy._core._multiarray_umath.__cpu_dispatch__``) a Haswell lacks, and a Nehalem
NPY_NO_AVX512 = "X86_V4 AVX512_ICL AVX512_SPR"
NPY_NO_AVX2 = "X86_V3 " + NPY_NO_AVX512
GLIBC_NO_FMA = "glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable,-AVX2,-FMA"
CONFIGS = {
    "no AVX-512": {"NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512},
    "no AVX2/FMA3": {"NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX2},
    "glibc no FMA": {"GLIBC_TUNABLES": GLIBC_NO_FMA},
    "Nehalem (all)": {"NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX2, "GLIBC_TUNABLES": GLIBC_NO_FMA,
                      "OPENBLAS_CORETYPE": "Nehalem"},
}

_DUMP = r'''
import sys
import numpy as np
from scipy import special, stats
N = int(sys.argv[2])
rng = np.random.default_rng(12345)
wide, small, unit = rng.uniform(-100, 100, N), rng.uniform(-np.pi, np.pi, N), rng.uniform(-1, 1, N)
pos = np.ldexp(rng.uniform(1.0, 2.0, N), rng.integers(-20, 20, N))  # (exact: no maths function)
y, x, base = rng.normal(0, 1, N), rng.normal(0, 1, N), rng.uniform(0.01, 10.0, N)
ties = rng.integers(0, 50, N).astype(float)
m, rows = rng.normal(0, 1, (2000, 3)), rng.normal(0, 1, (2000, 50))
out = {"exp": np.exp(rng.uniform(-50, 50, N)), "expm1": np.expm1(2 * unit), "log": np.log(pos),
       "log1p": np.log1p(pos), "power x**y": np.power(base, rng.uniform(-3, 3, N)), "x**1.5": base ** 1.5,
       "x**3": base ** 3, "x**2, **0.5, **-1": np.r_[base ** 2, base ** 0.5, base ** -1.0],
       "sin, cos": np.r_[np.sin(wide), np.cos(wide)], "tan": np.tan(small), "arctan2": np.arctan2(y, x),
       "arcsin, arccos": np.r_[np.arcsin(unit), np.arccos(unit)], "tanh": np.tanh(5 * unit), "cbrt": np.cbrt(pos),
       "sqrt, hypot, /": np.r_[np.sqrt(pos), np.hypot(y, x), y / x],
       "sum, mean, cumsum, norm(axis)": np.r_[rows.sum(1), rows.sum(0), wide.mean(), np.cumsum(wide[:9999]),
                                              np.linalg.norm(m, axis=1)],
       "einsum": np.einsum("ij,ij->i", m, m), "matmul, dot": np.r_[(m @ m[:3].T).ravel(), np.dot(y[:999], x[:999])],
       "argsort (ties)": np.argsort(ties).astype(float), "argsort stable": np.argsort(ties, kind="stable") * 1.0,
       "argpartition": np.argpartition(wide, 500)[:500] * 1.0, "sort": np.sort(wide),
       "norm.ppf (ndtri)": special.ndtri(rng.uniform(0.001, 0.999, N)), "t.cdf": stats.t.cdf(wide[:99999], 6.0)}
np.savez(sys.argv[1], **out)
'''


def _dump(path: Path, n: int, extra: dict) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES", "GLIBC_TUNABLES",
                                                            "OPENBLAS_CORETYPE")}
    subprocess.run([sys.executable, "-c", _DUMP, str(path), str(n)], env={**env, **extra}, check=True)


def _differ(a: np.ndarray, b: np.ndarray) -> str:
    diff = np.count_nonzero(a.view(np.uint64) != b.view(np.uint64))
    if not diff:
        return "="
    ulp = int(np.max(np.abs(a.view(np.int64) - b.view(np.int64))))
    return f"{100.0 * diff / a.size:.3g} % ({ulp} ulp)" if ulp < 10**6 else f"{100.0 * diff / a.size:.3g} %"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m comparisons.cpu_bits", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10**6, help="inputs per function (default 10**6)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        _dump(Path(tmp) / "host.npz", args.n, {})
        host = np.load(Path(tmp) / "host.npz")
        other = {}
        for i, (name, extra) in enumerate(CONFIGS.items()):
            _dump(Path(tmp) / f"{i}.npz", args.n, extra)
            other[name] = np.load(Path(tmp) / f"{i}.npz")
        print("| function | " + " | ".join(CONFIGS) + " |")
        print("|---" * (len(CONFIGS) + 1) + "|")
        for key in host.files:
            print(f"| {key} | " + " | ".join(_differ(host[key], other[c][key]) for c in CONFIGS) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
