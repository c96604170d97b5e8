"""Jobs over the library: one run, sweeps, the paper, the benchmark, the stress tests."""
