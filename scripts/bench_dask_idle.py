"""Dask's idle housekeeping: CPU used by an idle local cluster of the study runner's shape,
with Dask's default intervals and with robofmu.study.QUIET_DASK, as a table.

    .venv/bin/python scripts/bench_dask_idle.py [--workers 2] [--seconds 20]

"client process" is this process: the client, and the scheduler and nannies a LocalCluster
runs in it; "worker" is each worker process. Percent of one core over --seconds of idling
(after a 2-s settle), from psutil's process CPU times.
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def idle_cpu(workers: int, seconds: float, quiet: bool) -> tuple[float, list[float]]:
    import dask
    import psutil
    from distributed import Client, LocalCluster
    from robofmu.study import QUIET_DASK, local_cluster

    # The runner's cluster, or the same LocalCluster with the configuration as it is.
    cluster = local_cluster(workers) if quiet else LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
    with cluster, Client(cluster) as client:
        me = psutil.Process()
        procs = [psutil.Process(pid) for pid in client.run(os.getpid).values()]
        if quiet:
            assert all(c == QUIET_DASK for c in client.run(lambda: {k: dask.config.get(k) for k in QUIET_DASK}).values())
        time.sleep(2.0)

        def cpu(p):
            t = p.cpu_times()
            return t.user + t.system

        before = [cpu(me)] + [cpu(p) for p in procs]
        t0 = time.perf_counter()
        time.sleep(seconds)
        wall = time.perf_counter() - t0
        after = [cpu(me)] + [cpu(p) for p in procs]
    shares = [100 * (a - b) / wall for a, b in zip(after, before)]
    return shares[0], shares[1:]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    print(f"idle local cluster of {args.workers} workers, {args.seconds:g} s; load average {os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs")
    print()
    print("| configuration | client process, % of a core | each worker, % of a core |")
    print("|---|---|---|")
    for label, quiet in (("Dask defaults", False), ("robofmu.study.QUIET_DASK", True)):
        client, workers = idle_cpu(args.workers, args.seconds, quiet)
        print(f"| {label} | {client:.1f} | {', '.join(f'{w:.1f}' for w in workers)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
