"""Benchmark of the arm3 library: prints numbers, asserts nothing.

Run: .venv/bin/python tests/bench/bench_library.py [--n 10000] [--steps 40] [--repeats 7]

Reports medians over repeats of
  * us per plain-float RHS evaluation (``make_rhs``),            target <= 5 us
  * us per accepted adaptive DOPRI5 step for one trajectory (``advance``),
  * batch RK4 trajectory*steps/s at N members in one process,   target >= 3e6
    and its peak traced memory (tracemalloc) and RSS growth,    target <= 2 GB
  * the same with 2 worker processes, each integrating its own half of the members,
  * the pre-optimisation batch RK4 (9 sin/cos per RHS, no blocking) measured in the same
    run, so the speed-up is meaningful on a noisy shared machine.
The machine's load average is printed first: other jobs on a 2-core box slow every number.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time
import timeit
import tracemalloc

import arm3
import numpy as np
from arm3 import batch


def _members(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    base = arm3.ArmParameters()
    ps = [base.replace(m1=base.m1 * (1 + 0.05 * rng.standard_normal())) for _ in range(min(n, 64))]
    # Coefficients per member (cycled) so that the RHS uses (N,) arrays, as a grid does.
    k = batch.batch_coefficients([ps[i % len(ps)] for i in range(n)])
    # Angles spread over the circle: libm's sin/cos (the pre-optimisation code) is much
    # faster for the tiny angles of a start at theta = 0, which would flatter it.
    y0 = np.concatenate([rng.uniform(-np.pi, np.pi, (3, n)), rng.uniform(-1.0, 1.0, (3, n))])
    return k, y0


def legacy_batch_rhs(Y, k):
    """The batch RHS as first written (commit 8be0fa1): 9 sin/cos, fresh temporaries."""
    q1, q2, q3, u1, u2, u3 = Y
    d12, d13, d23 = q1 - q2, q1 - q3, q2 - q3
    d, e, f = k.b12 * np.cos(d12), k.b13 * np.cos(d13), k.b23 * np.cos(d23)
    s12, s13, s23 = k.b12 * np.sin(d12), k.b13 * np.sin(d13), k.b23 * np.sin(d23)
    w1, w2, w3 = u1 * u1, u2 * u2, u3 * u3
    T1, T2, T3 = -k.c1 * u1, -k.c2 * (u2 - u1), -k.c3 * (u3 - u2)
    F1 = k.G1 * np.sin(q1) - s12 * w2 - s13 * w3 + (T1 - T2)
    F2 = k.G2 * np.sin(q2) + s12 * w1 - s23 * w3 + (T2 - T3)
    F3 = k.G3 * np.sin(q3) + s13 * w1 + s23 * w2 + T3
    J1, J2, J3 = k.J1, k.J2, k.J3
    A11, A12, A13 = J2 * J3 - f * f, e * f - d * J3, d * f - J2 * e
    A22, A23, A33 = J1 * J3 - e * e, d * e - J1 * f, J1 * J2 - d * d
    inv = 1.0 / (J1 * A11 + d * A12 + e * A13)
    out = np.empty(Y.shape)
    out[0], out[1], out[2] = u1, u2, u3
    out[3] = (A11 * F1 + A12 * F2 + A13 * F3) * inv
    out[4] = (A12 * F1 + A22 * F2 + A23 * F3) * inv
    out[5] = (A13 * F1 + A23 * F2 + A33 * F3) * inv
    return out


def legacy_rk4(k, Y, steps, h):
    Y = Y.copy()
    for _ in range(steps):
        k1 = legacy_batch_rhs(Y, k)
        k2 = legacy_batch_rhs(Y + (h / 2) * k1, k)
        k3 = legacy_batch_rhs(Y + (h / 2) * k2, k)
        k4 = legacy_batch_rhs(Y + h * k3, k)
        Y += (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return Y


def bench_rhs(repeats: int) -> float:
    rhs = arm3.make_rhs(arm3.ArmParameters(c2=0.1))
    y, tau = (0.1, 0.2, 0.3, 1.0, -1.0, 0.5), (0.1, 0.0, -0.1)
    n = 20_000
    times = timeit.repeat(lambda: rhs(0.0, y, tau), number=n, repeat=repeats)
    return statistics.median(times) / n * 1e6


def bench_adaptive_step(repeats: int, rtol: float) -> tuple[float, int]:
    p = arm3.ArmParameters()
    rhs = arm3.make_rhs(p)
    tol = arm3.Tolerances(rtol=rtol, atol=rtol)
    s0 = arm3.IntegratorState(0.0, (0.0, 0.0, 0.0, 1.0, 1.0, 1.0))
    per_step, steps = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        s = arm3.advance(rhs, s0, 1.0, (0.0, 0.0, 0.0), tol)  # Table I case 2, upright
        per_step.append((time.perf_counter() - t0) / s.n_steps)
        steps = s.n_steps
    return statistics.median(per_step) * 1e6, steps


def _rk4_rate(n: int, steps: int, repeats: int, dt: float = 1e-3, legacy: bool = False):
    k, y0 = _members(n)
    t_out = np.array([0.0, steps * dt])
    rates, cpu_rates = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        if legacy:
            legacy_rk4(k, y0, steps, dt)
        else:
            batch.rk4(k, y0, t_out, dt=dt)
        rates.append(n * steps / (time.perf_counter() - t0))
        cpu_rates.append(n * steps / (time.process_time() - c0))
    # Wall-clock rate, and the rate per CPU-second of this process, which other jobs on
    # the machine disturb less (they still share caches and memory bandwidth).
    return statistics.median(rates), statistics.median(cpu_rates)


def _worker(args):
    n, steps, repeats, barrier = args
    barrier.wait()
    return _rk4_rate(n, steps, repeats)


def bench_rk4_two_processes(n: int, steps: int, repeats: int) -> float:
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        barrier = manager.Barrier(2)
        with ctx.Pool(2) as pool:
            rates = pool.map(_worker, [(n // 2, steps, repeats, barrier)] * 2)
    return sum(r[0] for r in rates), sum(r[1] for r in rates)


def bench_rk4_memory(n: int, steps: int) -> tuple[float, float]:
    import psutil

    k, y0 = _members(n)
    proc = psutil.Process()
    rss0 = proc.memory_info().rss
    tracemalloc.start()
    batch.rk4(k, y0, np.linspace(0.0, steps * 1e-3, 11), dt=1e-3)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20, (proc.memory_info().rss - rss0) / 2**20


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="batch members N")
    ap.add_argument("--steps", type=int, default=40, help="RK4 steps per repeat")
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; numpy {np.__version__}")
    print(f"{'single RHS (make_rhs)':44s} {bench_rhs(a.repeats):10.2f} us/eval   (target <= 5)")
    for rtol in (1e-12, 1e-8):
        us, steps = bench_adaptive_step(a.repeats, rtol)
        label = f"adaptive DOPRI5 step, I-2, rtol=atol={rtol:g}"
        print(f"{label:44s} {us:10.2f} us/step   ({steps} steps)")
    rate, cpu = _rk4_rate(a.n, a.steps, a.repeats)
    unit = "traj*steps/s wall, per CPU-s"
    print(f"{f'batch RK4, N={a.n}, 1 process':44s} {rate:10.3g} {cpu:10.3g} {unit} (target 3e6)")
    old, old_cpu = _rk4_rate(a.n, a.steps, a.repeats, legacy=True)
    label = "  same, pre-optimisation code"
    print(f"{label:44s} {old:10.3g} {old_cpu:10.3g} (x{cpu / old_cpu:.2f} per CPU-s)")
    rate2, cpu2 = bench_rk4_two_processes(a.n, a.steps, a.repeats)
    label = f"batch RK4, N={a.n}, 2 processes x {a.n // 2}"
    print(f"{label:44s} {rate2:10.3g} {cpu2:10.3g} {unit}, summed")
    peak, rss = bench_rk4_memory(a.n, a.steps)
    print(f"{f'batch RK4, N={a.n}, peak memory':44s} {peak:10.1f} MiB traced, RSS +{rss:.1f} MiB")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
