"""Benchmark (not a test): compile and run ``bench_kernel.cpp``: generic ``pinocchio::aba`` vs the planar kernel.

It is built against the Pinocchio headers and library of the ``pin`` wheel and
the Eigen headers of ``cmeel-eigen`` (``python -m cmeel cmake`` finds them), with
the C++ compiler on the PATH (``c++``), into a temporary directory.

Usage::

    python benchmarks/bench_kernel.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    prefixes = subprocess.run(
        [sys.executable, "-m", "cmeel", "cmake"], check=True, capture_output=True, text=True
    ).stdout.strip()
    flags = []
    for prefix in prefixes.split(":"):
        p = Path(prefix)
        for inc in (p / "include", p / "include" / "eigen3"):
            if inc.is_dir():
                flags.append(f"-I{inc}")
        if (p / "lib").is_dir():
            flags += [f"-L{p / 'lib'}", f"-Wl,-rpath,{p / 'lib'}"]
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bench_kernel"
        # the compile definitions Pinocchio's CMake package exports (pinocchio::pinocchio_headers)
        defs = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30"]
        defs += ["-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
        defs += ["-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]
        cmd = ["c++", "-O2", "-std=c++17", "-DNDEBUG", *defs, f"-I{HERE.parent / 'cpp'}", *flags]
        cmd += [str(HERE / "bench_kernel.cpp"), "-o", str(exe), "-lpinocchio_default"]
        subprocess.run(cmd, check=True)
        subprocess.run([str(exe)], check=True)


if __name__ == "__main__":
    main()
