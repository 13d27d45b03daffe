"""Benchmarks: each prints a table and writes JSON (and a plot where useful) under results/bench/."""
