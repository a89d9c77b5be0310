"""Benchmarks run by `olistvrp bench NAME`; one module each."""
