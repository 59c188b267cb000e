"""What `import pvfc` costs against `import pinocchio, numpy`, in fresh interpreters (target ≤ 1.5×).

python benchmarks/bench_import.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time


def seconds(code: str, repeats: int = 7) -> list[float]:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        times.append(time.perf_counter() - started)
    return times


def main() -> None:
    base, full = seconds("import pinocchio, numpy"), seconds("import pvfc")
    for label, times in (("import pinocchio, numpy", base), ("import pvfc", full)):
        print(f"{label:26s} best {min(times):.3f} s, median {statistics.median(times):.3f} s")
    print(f"ratio of the best: {min(full) / min(base):.2f}× (process start-up included in both)")


if __name__ == "__main__":
    main()
