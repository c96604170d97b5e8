"""From trajectories to numbers: peaks, power-law fits, the cross-check, the crossover."""
