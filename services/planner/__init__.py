"""Planner: the bounded goal list, incremental distance matrix and receding-horizon open TSP (Algorithm 1)."""
