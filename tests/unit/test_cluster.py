"""The local cluster's size: the cores this process may use."""

import os
import subprocess
import sys

from granchain.jobs import cluster


def test_the_local_cluster_counts_the_cores_this_process_may_use():
    program = "from granchain.jobs.cluster import usable_cores; print(usable_cores())"
    one = subprocess.run(["taskset", "-c", "0", sys.executable, "-c", program],
                         capture_output=True, text=True, timeout=60)
    assert one.returncode == 0 and one.stdout.strip() == "1"
    assert cluster.usable_cores() == len(os.sched_getaffinity(0))
